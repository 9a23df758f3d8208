// Errors in data are values: Status carries a one-line message, Result<T> a value or a Status.
#pragma once

#include <cassert>
#include <string>
#include <utility>
#include <variant>

namespace heed {

enum class ErrorCode {
  kOk = 0,
  kInvalidInput = 2,       // bad data or arguments: file, line and problem in the message
  kCannotFit = 3,          // a classifier cannot split the data (docs/method.md M8)
  kIo = 4,                 // a file could not be read or written
  kResourceExhausted = 5,  // out of memory (std::bad_alloc) or no thread could be started
  kOutputClosed = 6,       // the reader of a pipe, FIFO or socket closed it (EPIPE): the CLI stops
                           // quietly with exit 0, as `heed inspect R --jsonl - | head -1` wants
};

class Status {
 public:
  Status() = default;
  Status(ErrorCode code, std::string message) : code_(code), message_(std::move(message)) {}
  static Status Ok() { return {}; }
  bool ok() const { return code_ == ErrorCode::kOk; }
  ErrorCode code() const { return code_; }
  const std::string& message() const { return message_; }
  // Prefixes the message with context, e.g. a file name.
  Status WithContext(const std::string& context) const {
    if (ok()) return *this;
    return {code_, context + ": " + message_};
  }

 private:
  ErrorCode code_ = ErrorCode::kOk;
  std::string message_;
};

inline Status InvalidInput(std::string message) {
  return {ErrorCode::kInvalidInput, std::move(message)};
}
inline Status IoError(std::string message) { return {ErrorCode::kIo, std::move(message)}; }
inline Status OutputClosed(std::string message) {
  return {ErrorCode::kOutputClosed, std::move(message)};
}
inline Status CannotFit(std::string message) {
  return {ErrorCode::kCannotFit, std::move(message)};
}

// A value or an error (expected-style).
template <typename T>
class Result {
 public:
  Result(T value) : v_(std::move(value)) {}  // NOLINT(google-explicit-constructor)
  Result(Status status) : v_(std::move(status)) {  // NOLINT(google-explicit-constructor)
    assert(!std::get<Status>(v_).ok());
  }
  bool ok() const { return std::holds_alternative<T>(v_); }
  explicit operator bool() const { return ok(); }
  const Status& status() const {
    static const Status kOk;
    return ok() ? kOk : std::get<Status>(v_);
  }
  T& value() & { return std::get<T>(v_); }
  const T& value() const& { return std::get<T>(v_); }
  T&& value() && { return std::get<T>(std::move(v_)); }
  T& operator*() & { return value(); }
  const T& operator*() const& { return value(); }
  T* operator->() { return &value(); }
  const T* operator->() const { return &value(); }

 private:
  std::variant<T, Status> v_;
};

#define HEED_RETURN_IF_ERROR(expr)      \
  do {                                  \
    ::heed::Status heed_status_ = (expr); \
    if (!heed_status_.ok()) return heed_status_; \
  } while (0)

}  // namespace heed
