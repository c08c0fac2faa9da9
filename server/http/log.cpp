#include "log.hpp"

#include <unistd.h>

#include <chrono>
#include <ctime>
#include <mutex>

namespace lodglobe::serve {

void log_json(nlohmann::json event) {
  using namespace std::chrono;
  const auto now = system_clock::now();
  const std::time_t t = system_clock::to_time_t(now);
  const int ms = int(duration_cast<milliseconds>(now.time_since_epoch()).count() % 1000);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char ts[96];
  std::snprintf(ts, sizeof ts, "%04d-%02d-%02dT%02d:%02d:%02d.%03dZ", tm.tm_year + 1900, tm.tm_mon + 1, tm.tm_mday,
                tm.tm_hour, tm.tm_min, tm.tm_sec, ms);
  nlohmann::json line = {{"ts", ts}};
  line.update(event);
  // A request target can hold any byte; replace invalid UTF-8 rather than throw from a logger.
  std::string s = line.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
  s += '\n';
  static std::mutex mu;  // write(2) of a short line is atomic on a pipe, not on every file: be sure
  std::lock_guard lock(mu);
  for (size_t off = 0; off < s.size();) {
    const ssize_t w = ::write(2, s.data() + off, s.size() - off);
    if (w <= 0) break;
    off += size_t(w);
  }
}

}  // namespace lodglobe::serve
