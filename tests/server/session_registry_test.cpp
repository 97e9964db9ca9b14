// The session registry over both stores, with a test mode whose state is the
// list of values its calls applied: idle expiry on an injected clock, a
// restart over the same SQLite file, two registries (replicas) sharing one
// store, closes racing changes, 8 threads on one session, and store files
// that cannot be used.
#include "server/session_registry.h"

#include <gtest/gtest.h>
#include <sqlite3.h>
#include <unistd.h>

#include <atomic>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

namespace vantage::server {
namespace {

namespace fs = std::filesystem;

// A mode whose state is the values its calls applied, in order.
class ListSession final : public ModeSession {
 public:
  v1::SessionMode mode() const override { return v1::SESSION_MODE_ACTIVE; }
  std::string Snapshot() const override {
    std::ostringstream out;
    for (int v : values) out << v << ' ';
    return "list:" + out.str();
  }
  Status Restore(const std::string& state) override {
    if (state.rfind("list:", 0) != 0) return DataLoss("not a list");
    std::istringstream in(state.substr(5));
    values.clear();
    for (int v; in >> v;) values.push_back(v);
    return Status::Ok();
  }
  // Applies the request's cloud_intrinsics.width_px; 0 fails (and must change nothing).
  Status Observe(const v1::ObserveRequest& r, const CallContext&, v1::ObserveResponse* out) override {
    values.push_back(static_cast<int>(r.cloud_intrinsics().width_px()));
    if (r.cloud_intrinsics().width_px() == 0) return InvalidArgument("width 0");
    out->set_observations(static_cast<int>(values.size()));
    return Status::Ok();
  }
  Status GetBelief(const v1::GetBeliefRequest&, v1::GetBeliefResponse* out) const override {
    out->set_observations(static_cast<int>(values.size()));
    return Status::Ok();
  }
  void Describe(v1::SessionInfo* info) const override { info->set_observations(static_cast<int>(values.size())); }
  std::vector<int> values;
};

v1::ObserveRequest Value(int v) {
  v1::ObserveRequest r;
  r.mutable_cloud_intrinsics()->set_width_px(static_cast<std::uint32_t>(v));
  return r;
}

Status Apply(SessionRegistry& reg, const std::string& id, int v, std::int64_t* version = nullptr) {
  VANTAGE_ASSIGN_OR_RETURN(auto live, reg.Find(id));
  v1::ObserveResponse res;
  const v1::ObserveRequest req = Value(v);
  return reg.Change(*live, [&](ModeSession& s) { return s.Observe(req, {}, &res); }, version);
}

std::vector<int> ValuesOf(SessionRegistry& reg, const std::string& id) {
  auto live = reg.Find(id);
  EXPECT_TRUE(live.ok()) << live.status().ToString();
  if (!live.ok()) return {};
  std::lock_guard lock((*live)->mutex);
  return static_cast<const ListSession&>(*(*live)->session).values;
}

SessionRegistry::RebuildFn Rebuild() {
  return [](const SessionRecord&) -> Result<std::unique_ptr<ModeSession>> {
    return std::unique_ptr<ModeSession>(std::make_unique<ListSession>());
  };
}

struct FakeClock {
  double now = 1.7e9;
  WallClock fn() {
    return [this] { return now; };
  }
};

class Registry : public ::testing::TestWithParam<std::string> {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("vantage_registry_test_" + std::to_string(getpid()) + "_" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string Spec() const { return GetParam() == "memory" ? "memory:" : "sqlite:" + (dir_ / "sessions.db").string(); }
  std::unique_ptr<SessionRegistry> Make(RegistryOptions options = {}, WallClock clock = {}) {
    std::string notice;
    auto store = OpenSessionStore(Spec(), &notice);
    EXPECT_TRUE(store.ok()) << store.status().ToString();
    EXPECT_EQ(notice, "");
    auto reg = std::make_unique<SessionRegistry>(std::move(store).value(), options, clock, 7);
    reg->SetRebuild(Rebuild());
    return reg;
  }
  std::string NewSession(SessionRegistry& reg) {
    auto live = reg.Create(v1::SESSION_MODE_ACTIVE, "config", std::make_unique<ListSession>());
    EXPECT_TRUE(live.ok()) << live.status().ToString();
    return live.ok() ? (*live)->id : "";
  }
  fs::path dir_;
};

TEST_P(Registry, IdleSessionsExpireOnTheInjectedClockAndReadsKeepThemAlive) {
  FakeClock clock;
  RegistryOptions o;
  o.idle_timeout_s = 600;
  auto reg = Make(o, clock.fn());
  const std::string idle = NewSession(*reg), busy = NewSession(*reg);
  clock.now += 599;
  EXPECT_TRUE(reg->ExpireIdle()->empty());
  auto live = reg->Find(busy);
  ASSERT_TRUE(live.ok());
  ASSERT_TRUE(reg->Read(**live, [](const ModeSession&) { return Status::Ok(); }).ok());
  clock.now += 2;  // `idle` is now 601 s idle, `busy` 2 s
  const auto expired = reg->ExpireIdle();
  ASSERT_TRUE(expired.ok());
  EXPECT_EQ(*expired, std::vector<std::string>{idle});
  const auto gone = reg->Find(idle);
  EXPECT_EQ(gone.status().code(), StatusCode::kNotFound);
  EXPECT_NE(gone.status().message().find("expired 0 s ago after 600 s without a call"), std::string::npos)
      << gone.status().message();
  EXPECT_TRUE(reg->Find(busy).ok());
  clock.now += 601;
  EXPECT_EQ(reg->ExpireIdle()->size(), 1u);
  EXPECT_EQ(*reg->Count(), 0);
}

TEST_P(Registry, AFailedChangeChangesNothingAndAClosedSessionSaysSo) {
  FakeClock clock;
  auto reg = Make({}, clock.fn());
  const std::string id = NewSession(*reg);
  ASSERT_TRUE(Apply(*reg, id, 5).ok());
  EXPECT_EQ(Apply(*reg, id, 0).code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(ValuesOf(*reg, id), std::vector<int>{5});
  // A close that lands while a change is running: the change is not kept.
  auto live = reg->Find(id);
  ASSERT_TRUE(live.ok());
  v1::ObserveResponse res;
  const Status raced = reg->Change(**live, [&](ModeSession& s) {
    EXPECT_TRUE(reg->Close(id).ok());
    return s.Observe(Value(6), {}, &res);
  });
  EXPECT_EQ(raced.code(), StatusCode::kNotFound);
  EXPECT_NE(raced.message().find("was closed 0 s ago"), std::string::npos) << raced.message();
  EXPECT_EQ(reg->Close(id).code(), StatusCode::kNotFound);
  EXPECT_EQ(reg->Find("0123456789abcdef").status().code(), StatusCode::kNotFound);
  EXPECT_EQ(reg->Find("").status().code(), StatusCode::kInvalidArgument);
  // Ids from clients are cut short in messages.
  const auto long_id = reg->Find(std::string(8192, 'x'));
  EXPECT_LT(long_id.status().message().size(), 400u);
}

TEST_P(Registry, TheLimitOnOpenSessionsHolds) {
  RegistryOptions o;
  o.max_sessions = 3;
  auto reg = Make(o);
  for (int i = 0; i < 3; ++i) NewSession(*reg);
  auto over = reg->Create(v1::SESSION_MODE_ACTIVE, "config", std::make_unique<ListSession>());
  EXPECT_EQ(over.status().code(), StatusCode::kResourceExhausted);
  EXPECT_NE(over.status().message().find("--max-sessions 3"), std::string::npos) << over.status().message();
}

TEST_P(Registry, EightThreadsOnOneSessionNeverCorruptIt) {
  auto reg = Make();
  const std::string id = NewSession(*reg);
  constexpr int kThreads = 8, kCalls = 150;
  std::mutex order_mutex;
  std::vector<std::pair<std::int64_t, int>> accepted;  // (version after, value)
  std::atomic<int> failures{0}, reads{0};
  std::vector<std::thread> threads;
  for (int t = 0; t < kThreads; ++t)
    threads.emplace_back([&, t] {
      for (int k = 0; k < kCalls; ++k) {
        const int v = 1 + t * kCalls + k;
        std::int64_t version = 0;
        const Status st = Apply(*reg, id, v, &version);
        if (st.ok()) {
          std::lock_guard lock(order_mutex);
          accepted.push_back({version, v});
        } else {
          ++failures;
        }
        auto live = reg->Find(id);
        if (live.ok() && reg->Read(**live, [](const ModeSession&) { return Status::Ok(); }).ok()) ++reads;
      }
    });
  for (auto& th : threads) th.join();
  EXPECT_EQ(failures, 0);  // one process: calls are serialised, none is stale
  EXPECT_EQ(reads, kThreads * kCalls);
  std::sort(accepted.begin(), accepted.end());
  ListSession replay;
  for (size_t i = 0; i < accepted.size(); ++i) {
    EXPECT_EQ(accepted[i].first, static_cast<std::int64_t>(i) + 2) << "versions are consecutive";
    replay.values.push_back(accepted[i].second);
  }
  EXPECT_EQ(ValuesOf(*reg, id), replay.values);
}

INSTANTIATE_TEST_SUITE_P(Stores, Registry, ::testing::Values("memory", "sqlite"));

class SqliteRegistry : public Registry {};

TEST_P(SqliteRegistry, SessionsAndTheirClockSurviveARestart) {
  FakeClock clock;
  RegistryOptions o;
  o.max_sessions = 2;
  o.idle_timeout_s = 100;
  std::string id, other;
  {
    auto reg = Make(o, clock.fn());
    id = NewSession(*reg);
    other = NewSession(*reg);
    for (int v : {3, 1, 4}) ASSERT_TRUE(Apply(*reg, id, v).ok());
    ASSERT_TRUE(Apply(*reg, other, 9).ok());
  }  // the process "crashes": nothing is flushed on the way out but what was committed
  clock.now += 60;  // down for a minute
  auto reg = Make(o, clock.fn());
  EXPECT_EQ(ValuesOf(*reg, id), (std::vector<int>{3, 1, 4}));
  EXPECT_EQ(reg->Create(v1::SESSION_MODE_ACTIVE, "config", std::make_unique<ListSession>()).status().code(),
            StatusCode::kResourceExhausted);
  std::int64_t version = 0;
  ASSERT_TRUE(Apply(*reg, id, 1, &version).ok());
  EXPECT_EQ(version, 5);  // created at 1, three changes before the restart, one after
  clock.now += 39;  // `other` was last used 99 s ago (60 of them while the server was down), `id` 39 s ago
  EXPECT_TRUE(reg->ExpireIdle()->empty());
  clock.now += 2;
  EXPECT_EQ(*reg->ExpireIdle(), std::vector<std::string>{other});
}

TEST_P(SqliteRegistry, TwoReplicasOnOneStoreAbortTheStaleWriteAndThenSeeTheOther) {
  auto a = Make(), b = Make();
  const std::string id = NewSession(*a);
  EXPECT_EQ(ValuesOf(*b, id), std::vector<int>{});  // b loads it (version 1)
  ASSERT_TRUE(Apply(*a, id, 1).ok());               // version 2, by a
  const Status stale = Apply(*b, id, 2);
  EXPECT_EQ(stale.code(), StatusCode::kAborted);
  EXPECT_NE(stale.message().find("retry"), std::string::npos) << stale.message();
  ASSERT_TRUE(Apply(*b, id, 2).ok());  // b reloads version 2 and writes 3
  EXPECT_EQ(ValuesOf(*b, id), (std::vector<int>{1, 2}));
  EXPECT_EQ(Apply(*a, id, 3).code(), StatusCode::kAborted);
  EXPECT_EQ(ValuesOf(*a, id), (std::vector<int>{1, 2}));
}

TEST_P(SqliteRegistry, ACorruptStoreFileIsMovedAsideNamedAndANewOneServes) {
  const std::string path = (dir_ / "sessions.db").string();
  {
    std::ofstream f(path, std::ios::binary);
    f << std::string(8192, '\x5a');
  }
  std::string notice;
  auto store = OpenSqliteSessionStore(path, &notice);
  ASSERT_TRUE(store.ok()) << store.status().ToString();
  EXPECT_NE(notice.find(path), std::string::npos) << notice;
  EXPECT_NE(notice.find("unusable"), std::string::npos) << notice;
  int aside = 0;
  for (const auto& e : fs::directory_iterator(dir_)) aside += e.path().string().find(".unusable-") != std::string::npos;
  EXPECT_EQ(aside, 1);
  SessionRegistry reg(std::move(store).value(), {}, {}, 1);
  reg.SetRebuild(Rebuild());
  auto live = reg.Create(v1::SESSION_MODE_ACTIVE, "config", std::make_unique<ListSession>());
  ASSERT_TRUE(live.ok()) << live.status().ToString();
  ASSERT_TRUE(Apply(reg, (*live)->id, 8).ok());
}

TEST_P(SqliteRegistry, AStoreOfAnotherSchemaVersionIsMovedAside) {
  const std::string path = (dir_ / "sessions.db").string();
  {
    std::string notice;
    ASSERT_TRUE(OpenSqliteSessionStore(path, &notice).ok());
  }
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(path.c_str(), &db), SQLITE_OK);
  ASSERT_EQ(sqlite3_exec(db, "PRAGMA user_version=99", nullptr, nullptr, nullptr), SQLITE_OK);
  sqlite3_close(db);
  std::string notice;
  auto store = OpenSqliteSessionStore(path, &notice);
  ASSERT_TRUE(store.ok());
  EXPECT_NE(notice.find("schema version is 99"), std::string::npos) << notice;
}

INSTANTIATE_TEST_SUITE_P(Stores, SqliteRegistry, ::testing::Values("sqlite"));

TEST(MemoryRegistry, AnUnknownIdSaysThatTheStoreKeepsNothingAcrossRestarts) {
  SessionRegistry reg(MakeMemorySessionStore(), {}, {}, 1);
  const Status st = reg.Find("0123456789abcdef").status();
  EXPECT_EQ(st.code(), StatusCode::kNotFound);
  EXPECT_NE(st.message().find("keeps no sessions across restarts"), std::string::npos) << st.message();
}

}  // namespace
}  // namespace vantage::server
