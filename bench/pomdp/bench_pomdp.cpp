// bench/pomdp: the project's point-based solver on the POMDP of Table 5.1
// (Handlebottle, 6 yaws + "not a Handlebottle", 42 planning viewpoints) at
// several time budgets: the bounds on the expected discounted reward from the
// start (−cost) and the time to a 1% gap. It also exports the POMDP in
// Cassandra's .pomdp format (--pomdp-out FILE) so that SARSOP can solve the
// same problem (`pomdpsol FILE`), and writes the longest run's policy as APPL
// .policy XML (--policy-out FILE). Each time budget is a wall-time cap with
// no backup budget, and its row gives the backups done by then. With
// --backups N it also solves twice with a budget of N backups, the second
// time beside busy threads, and checks that both give the same policy bytes.
//
// Options: --json FILE, --db-cache DIR, --obs-samples N, --obs-views N,
//          --budgets S1,S2,..., --backups N, --pomdp-out FILE, --policy-out FILE, --seed S.
#include <CLI/CLI.hpp>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <limits>
#include <thread>
#include <vector>

#include "active_setup.h"
#include "bench_util.h"
#include "core/active/active_pomdp.h"
#include "core/active/pomdp_io.h"

using namespace vantage;
using nlohmann::json;
using bench::OrDie;

int main(int argc, char** argv) {
  std::string json_path, cache = "bench-cache", pomdp_out, policy_out;
  std::uint64_t seed = 1;
  std::int64_t backups = 0;
  std::vector<double> budgets{1, 5, 20, 60};
  ObservationModelOptions obs = bench::DissertationObservationModel();
  CLI::App app{
      "bench_pomdp: the project's point-based solver on the POMDP of Table 5.1 at several time budgets "
      "(bounds, time to a 1% gap); exports the POMDP for SARSOP and the longest run's policy."};
  bench::AddActiveSetupOptions(app, &json_path, &cache, &obs);
  app.add_option("--budgets", budgets, "Solver time budgets, seconds, comma-separated (S1,S2,...)")
      ->delimiter(',')
      ->check(bench::Positive())
      ->capture_default_str();
  app.add_option("--pomdp-out", pomdp_out,
                 "Export the POMDP in Cassandra's .pomdp format to FILE (for `pomdpsol FILE`)");
  app.add_option("--policy-out", policy_out, "Write the longest run's policy as APPL .policy XML to FILE");
  app.add_option("--seed", seed, "Seed of the solver")->capture_default_str();
  app.add_option("--backups", backups,
                 "Also solve twice with this budget of backups, the second time beside busy threads, and compare "
                 "the policy bytes (0 = skip)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  obs.num_threads = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  const bench::ActiveSetup setup = bench::LoadActiveSetup(cache, obs);
  const ObservationModel model =
      bench::ProjectModel(setup, OrDie(HypothesisSet::Create({{"handlebottle", YawHypotheses(6)}}), "hypotheses"));
  const ActivePomdpOptions options;
  const PomdpModel pomdp = OrDie(BuildActivePomdp(model, options), "POMDP");
  std::printf("POMDP: %d states, %d actions, %d observations, discount %.3f\n", pomdp.num_states, pomdp.num_actions,
              pomdp.num_observations, pomdp.discount);
  json out;
  out["bench"] = "pomdp";
  out["machine"] = bench::Machine();
  out["model"] = {{"states", pomdp.num_states},
                  {"actions", pomdp.num_actions},
                  {"observations", pomdp.num_observations},
                  {"discount", pomdp.discount}};
  if (!pomdp_out.empty()) {
    const auto s = WritePomdpFile(pomdp, pomdp_out);
    if (!s.ok()) return std::fprintf(stderr, "bench_pomdp: %s\n", s.ToString().c_str()), 1;
    auto back = OrDie(ParsePomdpFile(pomdp_out), "re-reading the export");
    std::printf("wrote %s (parses back: %d states)\n", pomdp_out.c_str(), back.num_states);
    out["pomdp_file"] = pomdp_out;
  }
  json runs = json::array();
  ActivePomdpPolicy longest;
  // Each budget with the viewpoint as an observed part (mixed observability,
  // the default) and as a plain POMDP, in the same run.
  for (double budget : budgets)
    for (const bool mixed : {true, false}) {
      ActivePomdpOptions variant = options;
      variant.mixed_observability = mixed;
      PomdpSolveLimits cap;
      cap.max_seconds = budget;
      const auto solved =
          OrDie(SolveActivePomdp(model, variant, std::numeric_limits<std::int64_t>::max(), seed, cap), "solve");
      const double gap = solved.upper_bound - solved.lower_bound;
      // Time to a gap of 1% of |lower bound| from the anytime history.
      double t_one_percent = -1;
      for (const auto& h : solved.history)
        if (h.upper - h.lower <= 0.01 * std::abs(h.lower)) {
          t_one_percent = h.elapsed_s;
          break;
        }
      std::printf(
          "%-5s budget %6.1f s: used %6.1f s, %7lld backups, bounds [%.3f, %.3f], gap %.3f (%.2f%%), %zu alpha "
          "vectors, 1%% gap at %s\n",
          mixed ? "mixed" : "plain", budget, solved.solve_seconds, static_cast<long long>(solved.solve_backups),
          solved.lower_bound, solved.upper_bound, gap, 100 * gap / std::abs(solved.lower_bound),
          solved.policy.alpha_vectors.size(),
          t_one_percent < 0 ? "not reached" : (std::to_string(t_one_percent) + " s").c_str());
      std::fflush(stdout);
      json history = json::array();
      for (const auto& h : solved.history) history.push_back({h.elapsed_s, h.backups, h.lower, h.upper});
      runs.push_back({{"budget_s", budget},
                      {"solver", mixed ? "mixed" : "plain"},
                      {"seconds", solved.solve_seconds},
                      {"backups", solved.solve_backups},
                      {"lower", solved.lower_bound},
                      {"upper", solved.upper_bound},
                      {"gap", gap},
                      {"alpha_vectors", solved.policy.alpha_vectors.size()},
                      {"time_to_1pct_gap_s", t_one_percent},
                      {"history", history}});
      if (mixed) longest = solved;
    }
  out["runs"] = runs;
  out["history_columns"] = {"elapsed_s", "backups", "lower", "upper"};
  if (backups > 0) {
    // The same budget twice: idle, then beside one busy thread per core.
    auto idle = OrDie(SolveActivePomdp(model, options, backups, seed), "solve (idle)");
    std::atomic<bool> done{false};
    std::vector<std::thread> busy;
    for (unsigned i = 0; i < std::max(1u, std::thread::hardware_concurrency()); ++i)
      busy.emplace_back([&done] {
        volatile double x = 1;
        while (!done) x = x * 1.0000001 + 1e-9;
      });
    auto loaded = OrDie(SolveActivePomdp(model, options, backups, seed), "solve (loaded)");
    done = true;
    for (auto& t : busy) t.join();
    const std::string a = OrDie(FormatPolicy(idle.policy), "policy"), b = OrDie(FormatPolicy(loaded.policy), "policy");
    std::printf("budget %lld backups: idle %.1f s, loaded %.1f s, bounds [%.3f, %.3f] (%s); policy bytes %s (%zu bytes)\n",
                static_cast<long long>(backups), idle.solve_seconds, loaded.solve_seconds, idle.lower_bound,
                idle.upper_bound, PomdpSolveStopName(idle.stop), a == b ? "identical" : "DIFFER", a.size());
    out["reproducible"] = {{"backups", backups},
                           {"idle_seconds", idle.solve_seconds},
                           {"loaded_seconds", loaded.solve_seconds},
                           {"lower", idle.lower_bound},
                           {"upper", idle.upper_bound},
                           {"stop", PomdpSolveStopName(idle.stop)},
                           {"identical_policy_bytes", a == b}};
  }
  if (!policy_out.empty()) {
    const auto s = SaveActivePolicy(longest, policy_out);
    if (!s.ok()) return std::fprintf(stderr, "bench_pomdp: %s\n", s.ToString().c_str()), 1;
    std::printf("wrote %s\n", policy_out.c_str());
  }
  if (!json_path.empty()) {
    std::ofstream f(json_path);
    f << out.dump(2) << "\n";
    std::printf("wrote %s\n", json_path.c_str());
  }
  return 0;
}
