// Errors kneeimu reports to its user: one line naming the place and the reason.
#pragma once

#include <stdexcept>
#include <string>

namespace kneeimu {

/// Thrown for every problem with the user's input or a result that cannot be trusted.
/// what() is "WHERE: REASON", where WHERE names a file and, when known, a line ("thigh.txt:42").
class Error : public std::runtime_error {
public:
    Error(std::string where, std::string reason)
        : std::runtime_error(where.empty() ? reason : where + ": " + reason),
          where_(std::move(where)), reason_(std::move(reason)) {}
    const std::string& where() const noexcept { return where_; }
    const std::string& reason() const noexcept { return reason_; }

private:
    std::string where_;
    std::string reason_;
};

/// A command-line error: an option's value, or options that do not go together, wrong whatever the
/// files hold (`--zero 5:1`, `--thigh` without `--shank`). The command exits 2, as for the parser's
/// own usage errors; a problem with the data or a file is an Error (exit 1).
class UsageError : public Error {
public:
    using Error::Error;
};

}  // namespace kneeimu
