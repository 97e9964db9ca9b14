#pragma once
// Error handling for the core library: functions that can fail on caller input
// return Status or Result<T>. Nothing in core aborts the process on bad input;
// the servers map StatusCode to grpc::StatusCode in one place.

#include <functional>
#include <optional>
#include <string>
#include <utility>
#include <variant>

namespace vantage {

enum class StatusCode {
  kOk = 0,
  kInvalidArgument,    // the caller's input is malformed (names the field)
  kNotFound,           // a named thing (file, model, session) does not exist
  kFailedPrecondition, // the call is valid but the state does not allow it
  kResourceExhausted,  // over a size or count limit
  kDataLoss,           // a file exists but is corrupt or of the wrong version
  kInternal,           // an invariant of ours broke: a bug
  kCancelled,          // the caller asked the work to stop (e.g. a should_stop hook said so)
  kDeadlineExceeded,   // the caller's deadline passed before the work finished
  kUnavailable,        // a service this one depends on does not answer now (retry later)
  kAborted,            // a concurrent change won (a stale version); retry with fresh state
  kUnimplemented,      // the request asks for something this build does not do
  kAlreadyExists,      // a thing to create exists already
  kPermissionDenied,   // the caller may not use this thing
  kUnauthenticated,    // the caller did not say who it is, or not credibly
};

const char* StatusCodeName(StatusCode code);

class [[nodiscard]] Status {
 public:
  Status() = default;
  Status(StatusCode code, std::string message) : code_(code), message_(std::move(message)) {}

  static Status Ok() { return {}; }
  bool ok() const { return code_ == StatusCode::kOk; }
  StatusCode code() const { return code_; }
  const std::string& message() const { return message_; }
  // "INVALID_ARGUMENT: camera.fx must be > 0 (got 0)"
  std::string ToString() const;

 private:
  StatusCode code_ = StatusCode::kOk;
  std::string message_;
};

inline Status InvalidArgument(std::string m) { return {StatusCode::kInvalidArgument, std::move(m)}; }
inline Status NotFound(std::string m) { return {StatusCode::kNotFound, std::move(m)}; }
inline Status FailedPrecondition(std::string m) { return {StatusCode::kFailedPrecondition, std::move(m)}; }
inline Status ResourceExhausted(std::string m) { return {StatusCode::kResourceExhausted, std::move(m)}; }
inline Status DataLoss(std::string m) { return {StatusCode::kDataLoss, std::move(m)}; }
inline Status Internal(std::string m) { return {StatusCode::kInternal, std::move(m)}; }
inline Status Cancelled(std::string m) { return {StatusCode::kCancelled, std::move(m)}; }
inline Status DeadlineExceeded(std::string m) { return {StatusCode::kDeadlineExceeded, std::move(m)}; }
inline Status Unavailable(std::string m) { return {StatusCode::kUnavailable, std::move(m)}; }
inline Status Aborted(std::string m) { return {StatusCode::kAborted, std::move(m)}; }
inline Status Unimplemented(std::string m) { return {StatusCode::kUnimplemented, std::move(m)}; }
inline Status AlreadyExists(std::string m) { return {StatusCode::kAlreadyExists, std::move(m)}; }
inline Status PermissionDenied(std::string m) { return {StatusCode::kPermissionDenied, std::move(m)}; }
inline Status Unauthenticated(std::string m) { return {StatusCode::kUnauthenticated, std::move(m)}; }

// A value or the Status that explains why there is none.
template <typename T>
class [[nodiscard]] Result {
 public:
  Result(T value) : v_(std::move(value)) {}            // NOLINT(google-explicit-constructor)
  Result(Status status) : v_(std::move(status)) {}     // NOLINT(google-explicit-constructor)

  bool ok() const { return std::holds_alternative<T>(v_); }
  const Status& status() const {
    static const Status kOk;
    return ok() ? kOk : std::get<Status>(v_);
  }
  T& value() & { return std::get<T>(v_); }
  const T& value() const& { return std::get<T>(v_); }
  T&& value() && { return std::get<T>(std::move(v_)); }
  T& operator*() & { return value(); }
  const T& operator*() const& { return value(); }
  T* operator->() { return &value(); }
  const T* operator->() const { return &value(); }

 private:
  std::variant<T, Status> v_;
};

// Asked by long work at its checkpoints (before each cluster is classified,
// between rollouts); a non-OK status (DEADLINE_EXCEEDED, CANCELLED) stops the
// work with that status.
using StopCheck = std::function<Status()>;

// A string from a client cut to at most `max_chars` for messages and logs
// ("abc…(8192 bytes)"): an 8 KB session id must not become an 8 KB status.
std::string Clip(const std::string& s, std::size_t max_chars = 64);

}  // namespace vantage

// Propagate a failed Status from an expression returning Status.
#define VANTAGE_RETURN_IF_ERROR(expr)            \
  do {                                           \
    ::vantage::Status _vantage_st = (expr);      \
    if (!_vantage_st.ok()) return _vantage_st;   \
  } while (0)

#define VANTAGE_CONCAT_INNER(a, b) a##b
#define VANTAGE_CONCAT(a, b) VANTAGE_CONCAT_INNER(a, b)
// VANTAGE_ASSIGN_OR_RETURN(auto mesh, LoadMesh(path));
#define VANTAGE_ASSIGN_OR_RETURN(lhs, expr)                                  \
  auto VANTAGE_CONCAT(_vantage_res_, __LINE__) = (expr);                     \
  if (!VANTAGE_CONCAT(_vantage_res_, __LINE__).ok())                         \
    return VANTAGE_CONCAT(_vantage_res_, __LINE__).status();                 \
  lhs = std::move(VANTAGE_CONCAT(_vantage_res_, __LINE__)).value()
