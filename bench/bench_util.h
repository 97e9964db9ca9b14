#pragma once
// Small helpers shared by the bench programs: timing, machine description and
// a CLI11 check (each program parses its flags with CLI11; every bench writes
// its figures as JSON to --json FILE).
#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <sys/utsname.h>
#include <thread>
#include <vector>

namespace vantage::bench {

inline double NowSeconds() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

// The q-quantile (0..1) by the nearest rank.
inline double Percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<size_t>(q * (v.size() - 1) + 0.5))];
}

inline double Median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

// Runs fn `repeats` times after `warmup` runs; returns each run's seconds.
template <typename F>
std::vector<double> Time(int repeats, int warmup, F&& fn) {
  for (int i = 0; i < warmup; ++i) fn();
  std::vector<double> t;
  for (int i = 0; i < repeats; ++i) {
    const double t0 = NowSeconds();
    fn();
    t.push_back(NowSeconds() - t0);
  }
  return t;
}

inline nlohmann::json Machine() {
  utsname u{};
  uname(&u);
  std::string cpu = "unknown";
  std::ifstream f("/proc/cpuinfo");
  for (std::string line; std::getline(f, line);)
    if (line.rfind("model name", 0) == 0) {
      cpu = line.substr(line.find(':') + 2);
      break;
    }
  return {{"cpu", cpu}, {"hardware_threads", std::thread::hardware_concurrency()}, {"kernel", u.release}};
}

// CLI11 check: a finite number > 0 (time budgets, step sizes). CLI11's own
// PositiveNumber accepts infinity and prints its range, up to 1.8e308, in full.
inline CLI::Validator Positive() {
  return CLI::Validator(
      [](std::string& s) -> std::string {
        char* end = nullptr;
        const double v = std::strtod(s.c_str(), &end);
        if (end == s.c_str() || *end != '\0' || !std::isfinite(v) || !(v > 0))
          return "must be a finite number > 0, not '" + s + "'";
        return {};
      },
      "POSITIVE");
}

}  // namespace vantage::bench
