// `cuetrack watch HOST:PORT`: a human-readable view of a track stream.
#pragma once

#include <iosfwd>
#include <string>

namespace cuetrack {

// Connects to `address` and prints one line to `out` per message. The
// address is HOST:PORT ("127.0.0.1:7878", "[::1]:7878", "localhost:7878"; an
// empty host means 127.0.0.1) or unix:PATH, the daemon's server.unix_path
// ("unix:/run/cuetrack/stream.sock"). With a non-empty `token` (the daemon's
// server.token), it is sent as the first line, as the server expects.
//   frame 13  tracks 5  latency 4.5 ms  ids 1 2 3 7 9
//   track 3 ended (frames 2-12, 11 frames)
//   end of stream (vtest, 795 frames)
// Every line is checked with validate_message; violations and seq gaps are
// reported on `err` as warnings and do not stop the watch. Stops after
// `max_messages` messages when >= 0.
// Returns 0 on a clean end (an "end" message, the server closing the
// connection, or max_messages reached); 1 on a malformed address, a
// connection failure ("cannot connect to ADDRESS: reason"), a lost
// connection, or an "error" message from the server (a wrong token is one).
int run_watch(const std::string& address, std::ostream& out, std::ostream& err,
              long max_messages = -1, const std::string& token = "");

}  // namespace cuetrack
