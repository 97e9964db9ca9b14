#pragma once
// The session model of the session server: every mode (ACTIVE,
// INTERACTIVE) is a ModeSession — its state, its snapshot to bytes and
// back, and the core calls behind each RPC. The service (session_service.h)
// finds the session, runs the mode's handler under the session's lock, and
// the registry (session_registry.h) commits the new snapshot to the store
// before the call returns. A handler that fails must leave the session as it
// was (the registry restores the last snapshot when it does not).
#include <chrono>
#include <string>

#include "core/common/status.h"
#include "vantage/v1/session.pb.h"

namespace vantage::server {

// What a handler may need of its call.
struct CallContext {
  std::chrono::system_clock::time_point deadline = std::chrono::system_clock::time_point::max();
  StopCheck stop;  // OK while the call should go on; DEADLINE_EXCEEDED / CANCELLED otherwise
};

class ModeSession {
 public:
  virtual ~ModeSession() = default;
  virtual v1::SessionMode mode() const = 0;
  virtual std::string Snapshot() const = 0;
  // DATA_LOSS for bytes that do not fit this session.
  virtual Status Restore(const std::string& state) = 0;

  virtual Status Observe(const v1::ObserveRequest& request, const CallContext& call,
                         v1::ObserveResponse* response) = 0;
  virtual Status NextBestView(v1::NextBestViewResponse* response);  // FAILED_PRECONDITION unless overridden
  virtual Status NextBestPush(const v1::NextBestPushRequest& request, const CallContext& call,
                              v1::NextBestPushResponse* response);  // FAILED_PRECONDITION unless overridden
  virtual Status GetBelief(const v1::GetBeliefRequest& request, v1::GetBeliefResponse* response) const = 0;
  // The mode's part of ListSessions.
  virtual void Describe(v1::SessionInfo* info) const = 0;
};

}  // namespace vantage::server
