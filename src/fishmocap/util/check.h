// Checks and errors: the first of the three error tiers (STYLE.md).
//
// Misuse of an API or invalid input throws fishmocap::Error, whose message
// names the source location and what was wrong. Library code never aborts and
// never prints; the CLI catches Error, prints its message on one line and
// exits non-zero.
#pragma once

#include <sstream>
#include <stdexcept>
#include <string>

namespace fishmocap {

// The one exception type of the project. what() is a complete, one-line,
// human-readable message.
class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

namespace internal {

// Builds the message of a failed check; streaming extra context is optional.
class CheckFailure {
 public:
  CheckFailure(const char* file, int line, const char* condition);
  // A failure whose message is the streamed context alone (FISHMOCAP_REQUIRE).
  CheckFailure() = default;
  template <typename T>
  CheckFailure& operator<<(const T& value) {
    stream_ << value;
    return *this;
  }
  [[noreturn]] void Throw() const;

 private:
  std::ostringstream stream_;
  std::string prefix_;
};

struct CheckThrower {
  // operator& binds looser than <<, so the whole streamed message is built
  // before the throw.
  [[noreturn]] void operator&(const CheckFailure& failure) const { failure.Throw(); }
};

}  // namespace internal
}  // namespace fishmocap

// FISHMOCAP_CHECK(condition) << "context";  throws fishmocap::Error when the
// condition is false. The message is "file:line: check 'condition' failed: context".
#define FISHMOCAP_CHECK(condition)  \
  if (condition) {                  \
  } else                            \
    ::fishmocap::internal::CheckThrower() & \
        ::fishmocap::internal::CheckFailure(__FILE__, __LINE__, #condition)

// FISHMOCAP_REQUIRE(condition) << "message";  for invalid input that a user
// can cause (a flag's value, a file's field): throws fishmocap::Error whose
// message is the streamed text alone, which must name the flag or file and
// what is wrong (no source location).
#define FISHMOCAP_REQUIRE(condition) \
  if (condition) {                   \
  } else                             \
    ::fishmocap::internal::CheckThrower() & ::fishmocap::internal::CheckFailure()

#define FISHMOCAP_CHECK_EQ(a, b) FISHMOCAP_CHECK((a) == (b)) << (a) << " vs " << (b) << ". "
#define FISHMOCAP_CHECK_GT(a, b) FISHMOCAP_CHECK((a) > (b)) << (a) << " vs " << (b) << ". "
#define FISHMOCAP_CHECK_GE(a, b) FISHMOCAP_CHECK((a) >= (b)) << (a) << " vs " << (b) << ". "
#define FISHMOCAP_CHECK_LT(a, b) FISHMOCAP_CHECK((a) < (b)) << (a) << " vs " << (b) << ". "

// Throws fishmocap::Error with a user-facing message (no source location):
// for invalid input files and arguments, where the message itself names the
// file and field.
#define FISHMOCAP_THROW(message_stream)              \
  do {                                               \
    std::ostringstream fishmocap_throw_stream_;      \
    fishmocap_throw_stream_ << message_stream;       \
    throw ::fishmocap::Error(fishmocap_throw_stream_.str()); \
  } while (false)
