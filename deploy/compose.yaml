# Vantage with Prometheus and Grafana, for one machine:
#
#   docker compose -f deploy/compose.yaml up --build        (or podman-compose -f deploy/compose.yaml up)
#
# Ports on the host: recognition gRPC 50051 (metrics 9464), session gRPC 50052
# (metrics 9092), Prometheus http://localhost:9090, Grafana http://localhost:3000
# (the "Vantage" dashboard; anonymous viewing, admin/admin to edit).
# Without Docker Hub (podman with a local base image, see
# docs/containers.md): VANTAGE_BASE_IMAGE=localhost/debian:bookworm.
name: vantage

# Both servers run the project image (../Dockerfile). Its entrypoint is the
# `vantage` CLI, so each service names its server as the entrypoint.
x-vantage-image: &vantage-image
  image: vantage:latest
  build:
    context: ..
    dockerfile: Dockerfile
    args:
      BASE_IMAGE: ${VANTAGE_BASE_IMAGE:-debian:bookworm}

services:
  recognition:
    <<: *vantage-image
    entrypoint: ["vantage-recognition"]
    # The server's defaults listen on 127.0.0.1 only; in a container it must
    # listen on all interfaces. Ports: the defaults of server/recognition_main.cpp.
    command:
      - --listen=0.0.0.0:50051
      - --metrics-listen=0.0.0.0:9464
      - --cache-dir=/var/cache/vantage
    ports:
      - "50051:50051"
      - "9464:9464"
    volumes:
      # The database trained on first start (~2 min on 2 cores, ~440 MB) is
      # cached here, so later starts load it in seconds.
      - recognition-cache:/var/cache/vantage
    # Healthy once the database is loaded: the image has no grpc_health_probe,
    # but it has the `vantage` CLI, whose ListModels call fails (UNAVAILABLE)
    # until the server is SERVING. start_period covers training on first start.
    healthcheck:
      test: ["CMD", "vantage", "models", "--server", "127.0.0.1:50051", "--timeout-s", "5"]
      interval: 15s
      timeout: 10s
      retries: 3
      start_period: 15m
    restart: unless-stopped

  session:
    <<: *vantage-image
    entrypoint: ["vantage-session"]
    command:
      - --listen=0.0.0.0:50052
      - --metrics-listen=0.0.0.0:9092
      - --recognition=recognition:50051
      - --cache-dir=/var/cache/vantage
    ports:
      - "50052:50052"
      - "9092:9092"
    volumes:
      - session-cache:/var/cache/vantage
    depends_on:
      recognition:
        condition: service_healthy
    # A TCP connect to the gRPC port with bash (in every Debian image): the
    # image has no gRPC health client for the session service.
    healthcheck:
      test: ["CMD", "bash", "-c", "exec 3<>/dev/tcp/127.0.0.1/50052"]
      interval: 15s
      timeout: 5s
      retries: 3
      start_period: 1m
    restart: unless-stopped

  prometheus:
    image: prom/prometheus:v2.53.0
    command:
      - --config.file=/etc/prometheus/prometheus.yml
      - --storage.tsdb.path=/prometheus
    ports:
      - "9090:9090"
    volumes:
      - ./prometheus/prometheus.yml:/etc/prometheus/prometheus.yml:ro
      - prometheus-data:/prometheus
    depends_on:
      - recognition
      - session
    restart: unless-stopped

  grafana:
    image: grafana/grafana:11.1.0
    environment:
      GF_AUTH_ANONYMOUS_ENABLED: "true"
      GF_AUTH_ANONYMOUS_ORG_ROLE: Viewer
      GF_DASHBOARDS_DEFAULT_HOME_DASHBOARD_PATH: /var/lib/grafana/dashboards/vantage.json
    ports:
      - "3000:3000"
    volumes:
      - ./grafana/provisioning:/etc/grafana/provisioning:ro
      - ./grafana/dashboards:/var/lib/grafana/dashboards:ro
      - grafana-data:/var/lib/grafana
    depends_on:
      - prometheus
    restart: unless-stopped

volumes:
  recognition-cache:
  session-cache:
  prometheus-data:
  grafana-data:
