#pragma once
// The one way tests run a program (the kneeimu command line above all): exit status, stdout and stderr
// apart (or merged in order), data fed on stdin, and a timeout after which the whole process group is
// killed so a hung command fails its test instead of the suite.
#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <stdexcept>
#include <string>
#include <vector>

extern char** environ;

namespace kneeimu::test {

struct RunOptions {
    std::string stdin_data;     ///< written to the program's stdin, then closed (empty: stdin is closed at once)
    double timeout_s = 240.0;   ///< after this the process group is killed and status is kTimedOut [s]
    bool merge_stderr = false;  ///< stderr into the same pipe as stdout, in the order written (`2>&1`)
};

struct CommandResult {
    static constexpr int kTimedOut = -2;
    int status = -1;  ///< exit code; 128 + signal number if killed by a signal; kTimedOut
    std::string out;  ///< stdout (and stderr, with merge_stderr)
    std::string err;  ///< stderr (empty with merge_stderr)
    bool exited_ok() const { return status == 0; }
};

/// Runs argv[0] (a path) with the arguments given, no shell.
inline CommandResult run_command(const std::vector<std::string>& argv, const RunOptions& opt = {}) {
    int in[2], out[2], err[2];
    if (::pipe2(in, O_CLOEXEC) != 0 || ::pipe2(out, O_CLOEXEC) != 0 || ::pipe2(err, O_CLOEXEC) != 0)
        throw std::runtime_error("pipe failed");
    posix_spawn_file_actions_t fa;
    posix_spawn_file_actions_init(&fa);
    posix_spawn_file_actions_adddup2(&fa, in[0], STDIN_FILENO);
    posix_spawn_file_actions_adddup2(&fa, out[1], STDOUT_FILENO);
    posix_spawn_file_actions_adddup2(&fa, opt.merge_stderr ? out[1] : err[1], STDERR_FILENO);
    posix_spawnattr_t at;
    posix_spawnattr_init(&at);
    posix_spawnattr_setflags(&at, POSIX_SPAWN_SETPGROUP);  // own group: a timeout kills its children too
    posix_spawnattr_setpgroup(&at, 0);
    std::vector<char*> args;
    for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
    args.push_back(nullptr);
    pid_t pid = -1;
    const int rc = ::posix_spawn(&pid, args[0], &fa, &at, args.data(), environ);
    posix_spawn_file_actions_destroy(&fa);
    posix_spawnattr_destroy(&at);
    ::close(in[0]);
    ::close(out[1]);
    ::close(err[1]);
    if (rc != 0) {
        ::close(in[1]);
        ::close(out[0]);
        ::close(err[0]);
        throw std::runtime_error("cannot start " + argv[0]);
    }
    ::signal(SIGPIPE, SIG_IGN);  // a program that does not read its stdin must not kill the test
    CommandResult r;
    std::size_t written = 0;
    int in_fd = in[1];
    if (opt.stdin_data.empty()) ::close(in_fd), in_fd = -1;
    // Non-blocking: a write of the rest of stdin must never wait while the program waits for us to
    // read its full stdout pipe (both would wait forever).
    else ::fcntl(in_fd, F_SETFL, ::fcntl(in_fd, F_GETFL) | O_NONBLOCK);
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(opt.timeout_s);
    bool out_open = true, err_open = true, timed_out = false;
    char buf[65536];
    while (out_open || err_open) {
        pollfd fds[3];
        nfds_t n = 0;
        if (out_open) fds[n++] = {out[0], POLLIN, 0};
        if (err_open) fds[n++] = {err[0], POLLIN, 0};
        if (in_fd >= 0) fds[n++] = {in_fd, POLLOUT, 0};
        const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now());
        if (left.count() <= 0) { timed_out = true; break; }
        if (::poll(fds, n, static_cast<int>(left.count())) < 0 && errno != EINTR) break;
        for (nfds_t i = 0; i < n; ++i) {
            if (fds[i].revents == 0) continue;
            if (fds[i].fd == in_fd) {
                const ssize_t w = ::write(in_fd, opt.stdin_data.data() + written, opt.stdin_data.size() - written);
                if (w > 0) written += static_cast<std::size_t>(w);
                if ((w < 0 && errno != EAGAIN) || written == opt.stdin_data.size()) ::close(in_fd), in_fd = -1;
                continue;
            }
            const ssize_t got = ::read(fds[i].fd, buf, sizeof buf);
            const bool is_out = fds[i].fd == out[0];
            if (got <= 0) (is_out ? out_open : err_open) = false;
            else (is_out ? r.out : r.err).append(buf, static_cast<std::size_t>(got));
        }
    }
    if (in_fd >= 0) ::close(in_fd);
    ::close(out[0]);
    ::close(err[0]);
    if (timed_out) ::kill(-pid, SIGKILL);
    int st = 0;
    while (::waitpid(pid, &st, 0) < 0 && errno == EINTR) {}
    r.status = timed_out ? CommandResult::kTimedOut : WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
    return r;
}

/// Runs a shell command line (redirections, pipes and quoting as /bin/sh has them).
inline CommandResult run_shell(const std::string& command_line, const RunOptions& opt = {}) {
    return run_command({"/bin/sh", "-c", command_line}, opt);
}

/// Runs the kneeimu command line under test: `kneeimu ARGS` through the shell, stdout and stderr merged
/// in order unless told otherwise (most tests read the message whichever stream it went to).
inline CommandResult run_cli(const std::string& args, RunOptions opt = {.stdin_data = {}, .timeout_s = 240.0, .merge_stderr = true}) {
    return run_shell(std::string(KNEEIMU_CLI) + " " + args, opt);
}

/// Same, stdout and stderr apart.
inline CommandResult run_cli_split(const std::string& args, RunOptions opt = {}) {
    opt.merge_stderr = false;
    return run_shell(std::string(KNEEIMU_CLI) + " " + args, opt);
}

}  // namespace kneeimu::test
