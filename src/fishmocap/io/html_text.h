// Text for the pages that fishmocap writes (the viewer, the pick page).
#pragma once

#include <string>

namespace fishmocap {

// Text that can sit inside a <script> element: "</" cannot end it. Only
// valid where "<\/" means "</": in JSON and JavaScript strings, regular
// expressions and comments, which is where "</" occurs in both.
std::string ScriptSafe(std::string text);

}  // namespace fishmocap
