#include "fishmocap/util/base64.h"

#include <algorithm>
#include <cstdint>

namespace fishmocap {

std::string Base64(const std::string& bytes) {
  static const char* const kAlphabet = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string text;
  text.reserve((bytes.size() + 2) / 3 * 4);
  for (size_t i = 0; i < bytes.size(); i += 3) {
    const size_t n = std::min<size_t>(3, bytes.size() - i);
    uint32_t word = uint32_t(static_cast<unsigned char>(bytes[i])) << 16;
    if (n > 1) word |= uint32_t(static_cast<unsigned char>(bytes[i + 1])) << 8;
    if (n > 2) word |= uint32_t(static_cast<unsigned char>(bytes[i + 2]));
    text += kAlphabet[(word >> 18) & 63];
    text += kAlphabet[(word >> 12) & 63];
    text += n > 1 ? kAlphabet[(word >> 6) & 63] : '=';
    text += n > 2 ? kAlphabet[word & 63] : '=';
  }
  return text;
}

}  // namespace fishmocap
