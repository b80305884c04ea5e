// Base64 (RFC 4648, with padding), for binary data inside text files such as
// HTML pages and glTF data URIs.
#pragma once

#include <string>

namespace fishmocap {

std::string Base64(const std::string& bytes);

}  // namespace fishmocap
