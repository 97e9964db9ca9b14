#include "server/session_mode.h"

namespace vantage::server {

Status ModeSession::NextBestView(v1::NextBestViewResponse*) {
  return FailedPrecondition("NextBestView is for ACTIVE sessions; this session is " +
                            v1::SessionMode_Name(mode()));
}

Status ModeSession::NextBestPush(const v1::NextBestPushRequest&, const CallContext&, v1::NextBestPushResponse*) {
  return FailedPrecondition("NextBestPush is for INTERACTIVE sessions; this session is " +
                            v1::SessionMode_Name(mode()));
}

}  // namespace vantage::server
