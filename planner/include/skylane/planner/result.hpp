#pragma once
// Result<T>: the value, or a message saying where and what went wrong. Used at the boundaries
// where outside input enters (files, CLI, DDS commands); the hot loop never builds one.
#include <string>
#include <utility>
#include <variant>

namespace skylane {

struct Error {
  std::string message;  // e.g. "city.geojson:12:5: features[3].geometry: polygon self-intersects"
};

template <class T>
class Result {
 public:
  Result(T value) : v_(std::move(value)) {}  // NOLINT(google-explicit-constructor)
  Result(Error e) : v_(std::move(e)) {}      // NOLINT(google-explicit-constructor)
  bool ok() const { return v_.index() == 0; }
  explicit operator bool() const { return ok(); }
  T& value() { return std::get<0>(v_); }
  const T& value() const { return std::get<0>(v_); }
  T& operator*() { return value(); }
  const T& operator*() const { return value(); }
  T* operator->() { return &value(); }
  const T* operator->() const { return &value(); }
  const std::string& error() const { return std::get<1>(v_).message; }

 private:
  std::variant<T, Error> v_;
};

}  // namespace skylane
