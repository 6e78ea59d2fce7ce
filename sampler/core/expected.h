// pixent: a small expected-like result for library calls that can fail with a message.
#pragma once

#include <optional>
#include <string>
#include <utility>
#include <variant>

namespace pixent {

// The error of a failed call: one line naming the file and what is wrong.
struct Error {
    std::string message;
};

template <typename T>
class Expected {
public:
    Expected(T value) : m_state(std::move(value)) {}
    Expected(Error error) : m_state(std::move(error)) {}

    explicit operator bool() const { return std::holds_alternative<T>(m_state); }
    bool has_value() const { return bool(*this); }
    T& value() { return std::get<T>(m_state); }
    const T& value() const { return std::get<T>(m_state); }
    T& operator*() { return value(); }
    const T& operator*() const { return value(); }
    T* operator->() { return &value(); }
    const T* operator->() const { return &value(); }
    const std::string& error() const { return std::get<Error>(m_state).message; }

private:
    std::variant<T, Error> m_state;
};

// The result of a call that returns nothing but may fail.
class Status {
public:
    Status() = default;
    Status(Error error) : m_error(std::move(error.message)) {}
    explicit operator bool() const { return !m_error; }
    const std::string& error() const { return *m_error; }

private:
    std::optional<std::string> m_error;
};

} // namespace pixent
