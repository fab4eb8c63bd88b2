// The viewer page's files (net/viewer/), embedded into the binary at build
// time by net/viewer/embed.cmake, so an installed daemon needs no files on
// disk. Served by net/http_server.cc.
#pragma once

#include <string_view>

namespace cuetrack {

struct HttpAsset {
  std::string_view path;          // URL path: "/", "/viewer.js", ...
  std::string_view content_type;  // "text/html; charset=utf-8", ...
  std::string_view body;
};

// The asset served at `path`, or nullptr.
const HttpAsset* find_http_asset(std::string_view path);

}  // namespace cuetrack
