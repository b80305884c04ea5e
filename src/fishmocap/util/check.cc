#include "fishmocap/util/check.h"

#include <cstring>

namespace fishmocap::internal {

CheckFailure::CheckFailure(const char* file, int line, const char* condition) {
  const char* base = std::strrchr(file, '/');
  prefix_ = std::string(base ? base + 1 : file) + ":" + std::to_string(line) + ": check '" +
            condition + "' failed";
}

void CheckFailure::Throw() const {
  const std::string context = stream_.str();
  if (prefix_.empty()) throw Error(context);
  throw Error(context.empty() ? prefix_ : prefix_ + ": " + context);
}

}  // namespace fishmocap::internal
