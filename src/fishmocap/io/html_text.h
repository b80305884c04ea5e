// Text for the pages that fishmocap writes (the viewer, the pick page).
#pragma once

#include <filesystem>
#include <string>

namespace fishmocap {

// Text that can sit inside a <script> element: "</" cannot end it. Only
// valid where "<\/" means "</": in JSON and JavaScript strings, regular
// expressions and comments, which is where "</" occurs in both.
std::string ScriptSafe(std::string text);

// `text` with <, >, & and " written as character references: safe as an
// element's text or a quoted attribute value in HTML and SVG.
std::string HtmlEscape(const std::string& text);

// The bytes of a file that a page embeds. Throws fishmocap::Error naming the
// file when it cannot be read.
std::string ReadPageFile(const std::filesystem::path& path);

}  // namespace fishmocap
