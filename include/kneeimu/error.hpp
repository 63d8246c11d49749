// Errors kneeimu reports to its user: one line naming the place and the reason.
#pragma once

#include <stdexcept>
#include <string>
#include <string_view>

namespace kneeimu {

/// `text` with its control bytes escaped: tab, LF, CR as \t \n \r, the others and DEL as \xNN;
/// every other byte (UTF-8 too) as it is, a backslash included, so escaping twice changes nothing.
/// A message quoting a file's text ('9.797<NUL>74') then stays whole and on one line.
inline std::string printable(std::string_view text) {
    std::string out;
    out.reserve(text.size());
    for (const char ch : text) {
        const auto c = static_cast<unsigned char>(ch);
        if (c >= 0x20 && c != 0x7f) {
            out += ch;
        } else if (c == '\t') {
            out += "\\t";
        } else if (c == '\n') {
            out += "\\n";
        } else if (c == '\r') {
            out += "\\r";
        } else {
            constexpr char kHex[] = "0123456789abcdef";
            out += "\\x";
            out += kHex[c >> 4];
            out += kHex[c & 0xf];
        }
    }
    return out;
}

/// Thrown for every problem with the user's input or a result that cannot be trusted.
/// what() is "WHERE: REASON", where WHERE names a file and, when known, a line ("thigh.txt:42").
/// Both are kept printable(): whatever text of a file a message quotes, it is one whole line.
class Error : public std::runtime_error {
public:
    Error(std::string where, std::string reason) : Error(Text{printable(where), printable(reason)}) {}
    const std::string& where() const noexcept { return where_; }
    const std::string& reason() const noexcept { return reason_; }

private:
    struct Text {
        std::string where, reason;
    };
    explicit Error(Text t)
        : std::runtime_error(t.where.empty() ? t.reason : t.where + ": " + t.reason),
          where_(std::move(t.where)), reason_(std::move(t.reason)) {}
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
