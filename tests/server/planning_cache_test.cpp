// The bounds of the solved-policy cache directory (no models, no servers).
#include "server/planning_cache.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <string>

namespace vantage::server {
namespace {

namespace fs = std::filesystem;

class PolicyCacheDir : public testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("vantage_policy_cache_" + std::to_string(getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  // A file of `bytes` bytes whose modification time is `age_s` seconds ago.
  std::string Write(const std::string& name, std::size_t bytes, int age_s) {
    const fs::path p = dir_ / name;
    std::ofstream(p) << std::string(bytes, 'x');
    fs::last_write_time(p, fs::file_time_type::clock::now() - std::chrono::seconds(age_s));
    return p.string();
  }
  bool Exists(const std::string& name) const { return fs::exists(dir_ / name); }
  fs::path dir_;
};

TEST_F(PolicyCacheDir, TheOldestGoFirstBeyondTheFileCount) {
  Write("active-policy-a.policy", 10, 300);
  Write("active-policy-b.policy", 10, 200);
  Write("active-policy-c.policy", 10, 100);
  const std::string newest = Write("active-policy-d.policy", 10, 0);
  Write("observation_model_x.bin", 10, 1000);  // not a policy: never touched
  EXPECT_EQ(TrimPolicyCache(dir_.string(), 2, 1 << 20, newest), 2);
  EXPECT_FALSE(Exists("active-policy-a.policy"));
  EXPECT_FALSE(Exists("active-policy-b.policy"));
  EXPECT_TRUE(Exists("active-policy-c.policy"));
  EXPECT_TRUE(Exists("active-policy-d.policy"));
  EXPECT_TRUE(Exists("observation_model_x.bin"));
  EXPECT_EQ(TrimPolicyCache(dir_.string(), 2, 1 << 20, newest), 0);
}

TEST_F(PolicyCacheDir, TheByteBoundKeepsTheNewestThatFitAndNeverTheKeptFile) {
  Write("active-policy-old.policy", 100, 200);
  Write("active-policy-mid.policy", 100, 100);
  // The kept file is older than both and larger than the bound alone: still kept.
  const std::string keep = Write("active-policy-keep.policy", 500, 300);
  EXPECT_EQ(TrimPolicyCache(dir_.string(), 10, 600, keep), 1);
  EXPECT_TRUE(Exists("active-policy-keep.policy"));
  EXPECT_TRUE(Exists("active-policy-mid.policy"));
  EXPECT_FALSE(Exists("active-policy-old.policy"));
  EXPECT_EQ(TrimPolicyCache(dir_.string(), 10, 0, keep), 1);
  EXPECT_TRUE(Exists("active-policy-keep.policy"));
  EXPECT_EQ(TrimPolicyCache((dir_ / "missing").string(), 1, 0, ""), 0);
}

}  // namespace
}  // namespace vantage::server
