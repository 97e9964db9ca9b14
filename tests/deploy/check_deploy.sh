#!/usr/bin/env bash
# Static check of deploy/ (no network, no containers, no cluster): every YAML
# and JSON file parses, and the files agree with each other and with the
# server sources:
#   - the gRPC and metrics ports in compose.yaml and k8s/ are the defaults of
#     server/<name>_main.cpp (`--listen`, `--metrics-listen`), on 0.0.0.0;
#   - the session server is pointed at the recognition service's gRPC port;
#   - Prometheus scrapes the metrics port of both servers;
#   - the Grafana datasource and dashboard provider match the compose mounts,
#     and the dashboard uses only metric names and labels that the server
#     sources register (server/metrics.cpp);
#   - k8s: gRPC probes on the gRPC port, resource requests, a cache volume,
#     scrape annotations, Services that select their pods, one session replica,
#     kustomization lists every manifest, no namespace anywhere; and, when
#     kubectl is installed, `kubectl kustomize deploy/k8s` renders (offline).
# Usage: check_deploy.sh [REPO_ROOT]   (default: the checkout this script is in)
set -u
ROOT="${1:-$(cd "$(dirname "$0")/../.." && pwd)}"
exec /usr/bin/python3 - "$ROOT" <<'PY'
import json, os, re, shutil, subprocess, sys

root = sys.argv[1]
deploy = os.path.join(root, "deploy")
passed, failed = 0, 0


def check(name, ok, detail=""):
    global passed, failed
    if ok:
        passed += 1
        print("ok   " + name)
    else:
        failed += 1
        print("FAIL " + name + (": " + detail if detail else ""))
    return ok


def finish():
    print("deploy check: %d passed, %d failed" % (passed, failed))
    sys.exit(1 if failed else 0)


try:
    import yaml
except ImportError:
    check("python3-yaml is installed (scripts/install-deps.sh)", False, "import yaml failed")
    finish()


def read(path):
    with open(path, encoding="utf-8") as f:
        return f.read()


# --- 1. every YAML and JSON file under deploy/ parses
docs = {}  # path relative to deploy/ -> list of documents
for dirpath, _, files in os.walk(deploy):
    for fn in sorted(files):
        path = os.path.join(dirpath, fn)
        rel = os.path.relpath(path, deploy)
        try:
            if fn.endswith((".yaml", ".yml")):
                docs[rel] = [d for d in yaml.safe_load_all(read(path)) if d is not None]
            elif fn.endswith(".json"):
                docs[rel] = [json.loads(read(path))]
            else:
                continue
            check("parses: deploy/" + rel, True)
        except Exception as e:  # noqa: BLE001 - report any parse error
            check("parses: deploy/" + rel, False, str(e).replace("\n", " "))
for needed in ["compose.yaml", "prometheus/prometheus.yml", "grafana/dashboards/vantage.json",
               "k8s/recognition.yaml", "k8s/session.yaml", "k8s/kustomization.yaml"]:
    check("exists: deploy/" + needed, needed in docs)
if failed:
    finish()


def doc(rel):
    return docs[rel][0] if docs.get(rel) else {}


# --- 2. the servers' default ports, from their sources
FALLBACK = {"session": {"grpc": 50052, "metrics": 9092}}  # documented defaults, until the source exists
servers = {}
for name in ["recognition", "session"]:
    src = os.path.join(root, "server", name + "_main.cpp")
    if not os.path.exists(src):
        print("note vantage-%s: no server/%s_main.cpp yet; expecting its documented defaults %s"
              % (name, name, FALLBACK[name]))
        servers[name] = dict(FALLBACK[name])
        continue
    ports = {}
    # `ServingFlags serving{"127.0.0.1:50051", "127.0.0.1:9464"};` (listen, metrics listen)
    m = re.search(r'ServingFlags\s+\w+\s*\{\s*"[^"]*:(\d+)"\s*,\s*"[^"]*:(\d+)"\s*\}', read(src))
    if m:
        ports = {"grpc": int(m.group(1)), "metrics": int(m.group(2))}
    check("server/%s_main.cpp: default gRPC and metrics ports found (%s)" % (name, ports),
          set(ports) == {"grpc", "metrics"})
    servers[name] = ports
if failed:
    finish()
all_ports = {p for s in servers.values() for p in s.values()}

dockerfile = read(os.path.join(root, "Dockerfile"))
exposed = {int(p) for line in re.findall(r"^EXPOSE\s+(.*)$", dockerfile, re.M) for p in re.findall(r"\d+", line)}
check("Dockerfile EXPOSEs only server default ports (%s)" % sorted(exposed), exposed <= all_ports,
      "unknown: %s" % sorted(exposed - all_ports))


def flag(args, name):
    """The value of --name=V or --name V in a list of arguments, or None."""
    args = [str(a) for a in (args or [])]
    for i, a in enumerate(args):
        if a.startswith(name + "="):
            return a.split("=", 1)[1]
        if a == name and i + 1 < len(args):
            return args[i + 1]
    return None


def check_listen_flags(where, name, args):
    ports = servers[name]
    for fl, kind in [("--listen", "grpc"), ("--metrics-listen", "metrics")]:
        v = flag(args, fl)
        check("%s: %s %s is 0.0.0.0:%d" % (where, fl, v, ports[kind]), v == "0.0.0.0:%d" % ports[kind])


# --- 3. compose.yaml
compose = doc("compose.yaml")
services = compose.get("services", {})
check("compose: services recognition, session, prometheus, grafana",
      {"recognition", "session", "prometheus", "grafana"} <= set(services), str(sorted(services)))
named_volumes = set((compose.get("volumes") or {}).keys())
for name in ["recognition", "session"]:
    s = services.get(name, {})
    where = "compose " + name
    build = s.get("build") or {}
    check(where + ": image vantage:latest", s.get("image") == "vantage:latest", str(s.get("image")))
    dockerfile_path = os.path.join(deploy, "..", build.get("dockerfile", "Dockerfile"))
    check(where + ": build context .. (the checkout, with its Dockerfile)",
          build.get("context") == ".." and os.path.exists(dockerfile_path), str(build))
    check(where + ": entrypoint vantage-" + name, s.get("entrypoint") == ["vantage-" + name], str(s.get("entrypoint")))
    cmd = s.get("command") or []
    check_listen_flags(where, name, cmd)
    published = set()
    for p in s.get("ports") or []:
        published.add(int(str(p).split(":")[-1].split("/")[0]))
    check(where + ": publishes its gRPC and metrics ports %s" % sorted(published),
          published == set(servers[name].values()))
    cache = flag(cmd, "--cache-dir")
    mounts = {}
    for v in s.get("volumes") or []:
        src, _, rest = str(v).partition(":")
        mounts[rest.split(":")[0]] = src
    check(where + ": --cache-dir %s is a named volume" % cache,
          cache is not None and mounts.get(cache) in named_volumes, str(mounts))
    hc = " ".join(str(t) for t in (s.get("healthcheck") or {}).get("test") or [])
    check(where + ": healthcheck probes the gRPC port (%s)" % hc,
          re.search(r"[:/]%d\b" % servers[name]["grpc"], hc) is not None)
rec = flag(services.get("session", {}).get("command"), "--recognition")
check("compose session: --recognition %s is recognition:%d" % (rec, servers["recognition"]["grpc"]),
      rec == "recognition:%d" % servers["recognition"]["grpc"])
check("compose prometheus: image prom/prometheus",
      str(services.get("prometheus", {}).get("image", "")).startswith("prom/prometheus"))

# Bind mounts: every ./ or ../ source exists; remember where the Prometheus and Grafana files go.
mount_target = {}  # path relative to deploy/ -> container path
for sname, s in services.items():
    for v in s.get("volumes") or []:
        parts = str(v).split(":")
        if len(parts) >= 2 and parts[0].startswith("."):
            rel = os.path.normpath(parts[0])
            check("compose %s: bind mount %s exists" % (sname, parts[0]), os.path.exists(os.path.join(deploy, rel)))
            mount_target[rel] = parts[1]
prom_cfg_target = mount_target.get(os.path.normpath("prometheus/prometheus.yml"))
prom_cmd_cfg = flag(services.get("prometheus", {}).get("command"), "--config.file") or "/etc/prometheus/prometheus.yml"
check("compose prometheus: prometheus/prometheus.yml mounted as its --config.file",
      prom_cfg_target == prom_cmd_cfg, "%s vs %s" % (prom_cfg_target, prom_cmd_cfg))
check("compose grafana: provisioning mounted at /etc/grafana/provisioning",
      mount_target.get(os.path.normpath("grafana/provisioning")) == "/etc/grafana/provisioning")
dash_target = mount_target.get(os.path.normpath("grafana/dashboards"))
check("compose grafana: dashboards mounted (%s)" % dash_target, dash_target is not None)

# --- 4. Prometheus scrapes both metrics ports
targets = []
for sc in doc("prometheus/prometheus.yml").get("scrape_configs") or []:
    for stc in sc.get("static_configs") or []:
        targets += [str(t) for t in stc.get("targets") or []]
for name in ["recognition", "session"]:
    want = "%s:%d" % (name, servers[name]["metrics"])
    check("prometheus scrapes %s" % want, want in targets, str(targets))
for t in targets:
    host, _, port = t.rpartition(":")
    if host in servers:
        check("prometheus target %s is a metrics port" % t, int(port) == servers[host]["metrics"])

# --- 5. Grafana: datasource, provider, dashboard
ds_uids = set()
for rel, ds in docs.items():
    if rel.startswith(os.path.join("grafana", "provisioning", "datasources")):
        for d in ds[0].get("datasources") or []:
            ds_uids.add(d.get("uid"))
            if d.get("type") == "prometheus":
                check("grafana datasource %s: url %s is the compose Prometheus" % (d.get("name"), d.get("url")),
                      d.get("url") == "http://prometheus:9090" and "prometheus" in services)
check("grafana: a provisioned datasource with a uid", bool(ds_uids - {None}))
provider_paths = []
for rel, ds in docs.items():
    if rel.startswith(os.path.join("grafana", "provisioning", "dashboards")):
        provider_paths += [(p.get("options") or {}).get("path") for p in ds[0].get("providers") or []]
check("grafana dashboard provider path %s is the dashboards mount" % provider_paths,
      dash_target is not None and dash_target in provider_paths)

# Metric names and labels as the servers register them with prometheus-cpp:
# BuildCounter()/BuildHistogram()/BuildGauge() .Name("...") or the names given
# to RequestMetrics, and label names
# in .Add({{"rpc", ...}, {"code", ...}}) (today all in server/metrics.cpp).
metric_src = "\n".join(read(os.path.join(root, "server", f)) for f in sorted(os.listdir(os.path.join(root, "server")))
                       if f.endswith(".cpp"))
histograms = set(re.findall(r'BuildHistogram\(\)\s*\.Name\("(\w+)"\)', metric_src))
metric_names = set(re.findall(r'Build(?:Counter|Gauge|Histogram|Summary)\(\)\s*\.Name\("(\w+)"\)', metric_src))
# The request metrics every server has: RequestMetrics({"<counter>", "<histogram>", "<gauge>", ...}).
for counter, histogram, gauge in re.findall(r'RequestMetrics\(\{"(\w+)",\s*"(\w+)",\s*"(\w+)"', metric_src):
    metric_names |= {counter, histogram, gauge}
    histograms.add(histogram)
labels = {"le", "job", "instance"}  # le: histogram buckets; job, instance: added by Prometheus
for group in re.findall(r'Add\(\s*\{((?:\s*\{\s*"\w+"\s*,[^{}]*\}\s*,?)+)\s*\}', metric_src):
    labels |= set(re.findall(r'\{\s*"(\w+)"\s*,', group))
check("server sources register metrics: %s, labels %s" % (sorted(metric_names), sorted(labels)),
      "vantage_recognition_requests_total" in metric_names and {"rpc", "code", "stage"} <= labels)


def panels_of(p):
    for x in p.get("panels") or []:
        yield x
        yield from panels_of(x)


dash = doc("grafana/dashboards/vantage.json")
exprs = []
for p in panels_of(dash):
    if p.get("type") == "row":
        continue
    title = p.get("title", "?")
    uid = (p.get("datasource") or {}).get("uid")
    check("dashboard panel '%s': datasource %s is provisioned" % (title, uid), uid in ds_uids)
    for t in p.get("targets") or []:
        e = t.get("expr", "")
        exprs.append(e)
        used = set(re.findall(r"\bvantage_\w+", e))
        unknown = [m for m in used if m not in metric_names
                   and not (re.sub(r"_(bucket|sum|count)$", "", m) in histograms)]
        check("dashboard panel '%s': metrics %s are registered" % (title, sorted(used)), used and not unknown,
              "not in server/metrics.cpp: %s" % unknown)
        used_labels = set()
        for grp in re.findall(r"\b(?:by|without)\s*\(([^)]*)\)", e):
            used_labels |= {x.strip() for x in grp.split(",") if x.strip()}
        for sel in re.findall(r"\{([^{}]*)\}", e):
            used_labels |= set(re.findall(r"(\w+)\s*(?:=~|!~|!=|=)", sel))
        used_labels |= set(re.findall(r"\{\{\s*(\w+)\s*\}\}", t.get("legendFormat", "")))
        check("dashboard panel '%s': labels %s exist" % (title, sorted(used_labels)), used_labels <= labels,
              "unknown: %s" % sorted(used_labels - labels))
alltext = "\n".join(exprs)
check("dashboard: request rate per RPC",
      re.search(r"sum by \(rpc\) \(rate\(vantage_recognition_requests_total\[", alltext) is not None)
for q in ["0.5", "0.99"]:
    check("dashboard: p%d latency per RPC from the histogram" % round(float(q) * 100),
          "histogram_quantile(%s, sum by (le, rpc) (rate(vantage_recognition_request_duration_seconds_bucket" % q
          in alltext)
check("dashboard: per-stage latency",
      "sum by (le, stage) (rate(vantage_recognition_stage_duration_seconds_bucket" in alltext)

# --- 6. Kubernetes manifests
k8s_dir = os.path.join(deploy, "k8s")
kust = doc("k8s/kustomization.yaml")
manifests = sorted(f for f in os.listdir(k8s_dir) if f.endswith((".yaml", ".yml")) and f != "kustomization.yaml")
check("kustomization lists every manifest %s" % manifests, sorted(kust.get("resources") or []) == manifests,
      str(kust.get("resources")))
check("kustomization sets no namespace", "namespace" not in kust)
objects = [o for f in manifests for o in docs[os.path.join("k8s", f)]]
check("k8s: no object has a namespace",
      all("namespace" not in (o.get("metadata") or {}) for o in objects))
deployments = {o["metadata"]["name"]: o for o in objects if o.get("kind") == "Deployment"}
k8s_services = {o["metadata"]["name"]: o for o in objects if o.get("kind") == "Service"}
for name in ["recognition", "session"]:
    d = deployments.get(name)
    if not check("k8s: Deployment %s" % name, d is not None):
        continue
    where = "k8s deployment " + name
    pod = d["spec"]["template"]
    pod_labels = (pod.get("metadata") or {}).get("labels") or {}
    check(where + ": selector matches the pod labels",
          (d["spec"].get("selector") or {}).get("matchLabels", {}).items() <= pod_labels.items())
    c = pod["spec"]["containers"][0]
    check(where + ": runs vantage-" + name, c.get("command") == ["vantage-" + name], str(c.get("command")))
    args = c.get("args") or []
    check_listen_flags(where, name, args)
    cports = {p.get("name"): p.get("containerPort") for p in c.get("ports") or []}
    check(where + ": containerPorts grpc/metrics %s" % cports,
          cports == {"grpc": servers[name]["grpc"], "metrics": servers[name]["metrics"]})
    for probe in ["readinessProbe", "livenessProbe"]:
        port = ((c.get(probe) or {}).get("grpc") or {}).get("port")
        check(where + ": %s is a gRPC probe on %s" % (probe, port), port == servers[name]["grpc"])
    if "startupProbe" in c:
        port = (c["startupProbe"].get("grpc") or {}).get("port")
        check(where + ": startupProbe is a gRPC probe on %s" % port, port == servers[name]["grpc"])
    req = (c.get("resources") or {}).get("requests") or {}
    check(where + ": cpu and memory requests %s" % req, "cpu" in req and "memory" in req)
    cache = flag(args, "--cache-dir")
    vm = {m.get("mountPath"): m.get("name") for m in c.get("volumeMounts") or []}
    vols = {v.get("name") for v in pod["spec"].get("volumes") or []}
    check(where + ": --cache-dir %s is a mounted volume" % cache, cache in vm and vm[cache] in vols)
    ann = (pod.get("metadata") or {}).get("annotations") or {}
    check(where + ": prometheus scrape annotations on the metrics port",
          ann.get("prometheus.io/scrape") == "true" and ann.get("prometheus.io/port") == str(servers[name]["metrics"]),
          str(ann))
    svc = k8s_services.get(name)
    if check("k8s: Service %s" % name, svc is not None):
        sel = svc["spec"].get("selector") or {}
        check("k8s service %s: selects the pods" % name, bool(sel) and sel.items() <= pod_labels.items())
        sports = {}
        for p in svc["spec"].get("ports") or []:
            tp = p.get("targetPort", p.get("port"))
            sports[p.get("port")] = cports.get(tp, tp) if isinstance(tp, str) else tp
        want = {v: v for v in servers[name].values()}
        check("k8s service %s: ports %s are the server's" % (name, sports), sports == want)
sess = deployments.get("session", {}).get("spec", {})
check("k8s session: exactly 1 replica (in-memory sessions)", sess.get("replicas") == 1)
check("k8s session: Recreate strategy (never two session pods)", (sess.get("strategy") or {}).get("type") == "Recreate")
rec = flag(deployments.get("session", {}).get("spec", {}).get("template", {}).get("spec", {})
           .get("containers", [{}])[0].get("args"), "--recognition")
rport = servers["recognition"]["grpc"]
check("k8s session: --recognition %s is the recognition Service's gRPC port" % rec,
      rec == "recognition:%d" % rport and "recognition" in k8s_services
      and any(p.get("port") == rport for p in k8s_services["recognition"]["spec"]["ports"]))

# kustomize renders the directory (offline), when kubectl is installed.
kubectl = shutil.which("kubectl")
if kubectl:
    try:
        r = subprocess.run([kubectl, "kustomize", k8s_dir], capture_output=True, text=True, timeout=60)
        check("kubectl kustomize deploy/k8s renders", r.returncode == 0, r.stderr.strip())
    except subprocess.TimeoutExpired:
        check("kubectl kustomize deploy/k8s renders", False, "timed out")
else:
    print("note kubectl is not installed; not rendering deploy/k8s with kustomize")
finish()
PY
