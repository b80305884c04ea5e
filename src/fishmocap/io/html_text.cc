#include "fishmocap/io/html_text.h"

#include <fstream>
#include <sstream>

#include "fishmocap/util/check.h"

namespace fishmocap {

std::string ScriptSafe(std::string text) {
  for (size_t at = text.find("</"); at != std::string::npos; at = text.find("</", at + 3)) {
    text.replace(at, 2, "<\\/");
  }
  return text;
}

std::string ReadPageFile(const std::filesystem::path& path) {
  std::ifstream stream(path, std::ios::binary);
  FISHMOCAP_CHECK(bool(stream)) << path.string() << ": cannot read the file";
  std::ostringstream text;
  text << stream.rdbuf();
  return text.str();
}

std::string HtmlEscape(const std::string& text) {
  std::string escaped;
  for (char c : text) {
    switch (c) {
      case '<':
        escaped += "&lt;";
        break;
      case '>':
        escaped += "&gt;";
        break;
      case '&':
        escaped += "&amp;";
        break;
      case '"':
        escaped += "&quot;";
        break;
      default:
        escaped += c;
    }
  }
  return escaped;
}

}  // namespace fishmocap
