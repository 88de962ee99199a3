#include "lidarcast/client_tools/capture_period.h"

namespace lidarcast::client {

int64_t CapturePeriodUs(const v1::SessionOptions& session, const v1::ModelInfo& info) {
  return session.period_us() > 0 ? session.period_us()
         : info.period_us() > 0  ? info.period_us()
                                 : 100000;
}

}  // namespace lidarcast::client
