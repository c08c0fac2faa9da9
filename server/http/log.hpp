// One JSON object per line on stderr: every request, every WebSocket session, every data set loaded
// or skipped. One line per event so that log shippers (journald, Loki, jq) need no parser of ours.
#pragma once
#include <nlohmann/json.hpp>

namespace lodglobe::serve {

// Adds "ts" (UTC, milliseconds) and writes the line with one write(2): lines from several threads
// never interleave.
void log_json(nlohmann::json event);

}  // namespace lodglobe::serve
