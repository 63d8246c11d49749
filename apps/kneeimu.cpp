// kneeimu: the command line. Each subcommand is one run of the pipeline
// read -> align -> calibrate -> angle -> gait -> write; errors end in one line and a non-zero exit:
// 1 for a problem with the data or the files, 2 for a command-line (usage) error, 70 for an
// internal error (a bug).
#include <algorithm>
#include <cerrno>
#include <filesystem>
#include <cstdio>
#include <cstring>
#include <exception>
#include <iostream>
#include <regex>
#include <sstream>
#include <string>
#include <string_view>
#include <system_error>
#include <vector>

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include "cli.hpp"
#include "kneeimu/error.hpp"

namespace {

constexpr int kExitError = 1, kExitUsage = 2, kExitInternal = 70;

std::vector<std::string> option_names(const CLI::App& cmd) {
    std::vector<std::string> names;
    for (const CLI::Option* o : cmd.get_options()) {
        for (const auto& l : o->get_lnames()) names.push_back("--" + l);
        for (const auto& s : o->get_snames()) names.push_back("-" + s);
    }
    return names;
}

std::vector<std::string> command_names(const CLI::App& app) {
    std::vector<std::string> names;
    for (const CLI::App* s : app.get_subcommands([](const CLI::App*) { return true; })) names.push_back(s->get_name());
    return names;
}

// CLI11's and the system's messages (they quote arguments and paths): line breaks as spaces, other
// control bytes escaped as in kneeimu::Error.
std::string one_line(std::string s) {
    for (auto& c : s)
        if (c == '\n' || c == '\r') c = ' ';
    while (!s.empty() && s.back() == ' ') s.pop_back();
    return kneeimu::printable(s);
}

std::string with_suggestion(const std::string& what, const std::string& word, const std::vector<std::string>& names) {
    const std::string s = kneeimu::closest_name(word, names);
    return s.empty() ? what : fmt::format("{} (did you mean {}?)", what, s);
}

/// The first argument the parser did not take, as a message; "" if there is none.
std::string unknown_argument(CLI::App& app) {
    CLI::App* cmd = app.get_subcommands().empty() ? nullptr : app.get_subcommands().front();
    std::vector<std::string> left = cmd ? cmd->remaining() : std::vector<std::string>{};
    for (const auto& a : app.remaining()) left.push_back(a);
    for (const auto& a : left) {
        if (a.size() > 1 && a[0] == '-') {
            const std::string name = a.substr(0, a.find('='));
            return with_suggestion(fmt::format("unknown option {}{}", name, cmd ? " for " + cmd->get_name() : ""),
                                   name, option_names(cmd ? *cmd : app));
        }
    }
    if (!left.empty()) {
        if (!cmd) return with_suggestion("unknown command " + left.front(), left.front(), command_names(app));
        return fmt::format("unexpected argument '{}' for {} (see kneeimu {} --help)", left.front(), cmd->get_name(),
                           cmd->get_name());
    }
    return {};
}

/// CLI11's message of a usage error in kneeimu's words, on one line.
std::string usage_message(CLI::App& app, const CLI::ParseError& e) {
    if (std::string u = unknown_argument(app); !u.empty()) return u;
    std::string m = one_line(e.what());
    // CLI11's IsMember/CheckedTransformer text ("--x: Check V value in {a,b} FAILED"), as a list.
    const std::regex member(R"re(^(\S+): Check (.*) value in \{([^}]*)\}(?: OR \{[^}]*\})? FAILED$)re");
    const std::regex not_in(R"re(^(\S+): (.*) not in \{([^}]*)\}$)re");
    std::smatch mm;
    if (std::regex_match(m, mm, member) || std::regex_match(m, mm, not_in)) {
        std::string list;
        std::stringstream ss(mm[3].str());
        for (std::string v; std::getline(ss, v, ',');) list += (list.empty() ? "" : ", ") + v.substr(0, v.find("->"));
        return fmt::format("{}: '{}' is not allowed: use one of {}", mm[1].str(), mm[2].str(), list);
    }
    if (e.get_name() == "RequiredError") {
        const auto is = m.rfind(" is required");
        if (m == "A subcommand is required") m = "no command given (kneeimu --help lists them)";
        else if (is != std::string::npos && is + 12 == m.size()) m = "missing " + m.substr(0, is);
    }
    return m;
}

/// Standard output must have taken everything: a full disk or a closed file is an error (a
/// closed pipe ends the process by SIGPIPE before this, quietly, as `head` expects).
/// `printed_errno`: errno after what printed last (CLI11 flushes --version's line itself, so a failed
/// write's errno is known only there, not at the flush below).
bool stdout_ok(int printed_errno) {
    errno = 0;
    std::cout.flush();
    int err = errno ? errno : printed_errno;
    const bool flushed = std::fflush(stdout) == 0;
    if (errno) err = errno;
    const bool ok = flushed && !std::ferror(stdout) && std::cout.good();
    if (!ok && err != EPIPE)
        fmt::print(stderr, "kneeimu: error: standard output: write failed: {}\n", err ? std::strerror(err) : "write error");
    return ok || err == EPIPE;
}

/// The commands, in the order of the top-level help.
struct Command {
    std::string_view name;
    void (*add)(CLI::App&);
};
constexpr Command kCommands[] = {{"simulate", kneeimu::cli::register_simulate}, {"calibrate", kneeimu::cli::register_calibrate},
                                 {"angle", kneeimu::cli::register_angle},       {"demo", kneeimu::cli::register_demo},
                                 {"info", kneeimu::cli::register_info},         {"gait", kneeimu::cli::register_gait},
                                 {"stream", kneeimu::cli::register_stream},     {"report", kneeimu::cli::register_report},
                                 {"batch", kneeimu::cli::register_batch}};

/// Registers what this run needs: only the command it names (every command's options together cost
/// about 2 ms at each start, issue 16.4), none for a lone --version, else all (the top-level help,
/// suggestions for a mistyped command).
void register_commands(CLI::App& app, int argc, char** argv) {
    const std::string_view first = argc > 1 ? argv[1] : "";
    if (argc == 2 && first == "--version") return;
    for (const Command& c : kCommands)
        if (c.name == first) return c.add(app);
    for (const Command& c : kCommands) c.add(app);
}

}  // namespace

int main(int argc, char** argv) {
    using namespace kneeimu::cli;
    CLI::App app{"kneeimu: knee flexion angle and gait from two IMUs (thigh, shank)"};
    app.require_subcommand(1);
    app.set_version_flag("--version", "kneeimu 0.1.0");
    register_commands(app, argc, argv);
    // A mistyped command is an error even with --help after it (CLI11 would print the top help).
    if (argc > 1 && argv[1][0] != '-') {
        const auto names = command_names(app);
        if (std::find(names.begin(), names.end(), argv[1]) == names.end()) {
            fmt::print(stderr, "kneeimu: error: {}\n",
                       with_suggestion(fmt::format("unknown command {}", argv[1]), argv[1], names));
            return kExitUsage;
        }
    }
    int status = 0, printed_errno = 0;
    const auto print_and_exit = [&](const CLI::ParseError& e) {
        errno = 0;
        const int s = app.exit(e);
        printed_errno = errno;
        return s;
    };
    try {
        app.parse(argc, argv);
    } catch (const CLI::CallForHelp& e) {
        status = print_and_exit(e);
    } catch (const CLI::CallForAllHelp& e) {
        status = print_and_exit(e);
    } catch (const CLI::CallForVersion& e) {
        status = print_and_exit(e);
    } catch (const CLI::Success& e) {
        status = print_and_exit(e);
    } catch (const CLI::RuntimeError& e) {
        status = e.get_exit_code();  // a command's own exit status (batch: some trials failed)
    } catch (const CLI::ParseError& e) {
        std::fflush(stdout);
        fmt::print(stderr, "kneeimu: error: {}\n", usage_message(app, e));
        return kExitUsage;
    } catch (const kneeimu::UsageError& e) {  // an option checked after parsing
        std::fflush(stdout);
        fmt::print(stderr, "kneeimu: error: {}\n", e.what());
        return kExitUsage;
    } catch (const kneeimu::Error& e) {
        std::fflush(stdout);
        fmt::print(stderr, "kneeimu: error: {}\n", e.what());
        status = kExitError;
    } catch (const std::filesystem::filesystem_error& e) {
        fmt::print(stderr, "kneeimu: error: {}\n", one_line(e.what()));
        status = kExitError;
    } catch (const std::system_error& e) {
        // fmt::print throws this when standard output cannot be written (e.g. a full disk).
        if (!std::ferror(stdout)) {
            fmt::print(stderr, "kneeimu: internal error: {}\n", e.what());
            return kExitInternal;
        }
        if (e.code().value() != EPIPE) fmt::print(stderr, "kneeimu: error: standard output: {}\n", e.what());
        return kExitError;
    } catch (const std::exception& e) {
        std::fflush(stdout);
        fmt::print(stderr, "kneeimu: internal error: {}\n", e.what());
        return kExitInternal;
    }
    if (!stdout_ok(printed_errno) && status == 0) status = kExitError;
    return status;
}
