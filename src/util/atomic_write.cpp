#include "util/atomic_write.hpp"

#include <fcntl.h>
#include <limits.h>
#include <signal.h>
#include <sys/stat.h>
#include <unistd.h>

#include <ext/stdio_filebuf.h>

#include <atomic>
#include <cerrno>
#include <csignal>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <random>
#include <string>

#include <fmt/format.h>

#include "kneeimu/error.hpp"

namespace fs = std::filesystem;

namespace kneeimu::detail {

// ---- Registry of live temporaries (removed by the signal handler) --------------------------------

namespace {

constexpr int kSlots = 256;
// state: 0 free, 1 being filled or emptied, 2 live (the handler unlinks only live slots).
struct Slot {
    std::atomic<int> state{0};
    char path[PATH_MAX]{};
};
// constinit: zero bytes the loader maps, not 1 MB a constructor writes at every start (issue 16.4).
constinit Slot g_slots[kSlots];
std::atomic<int> g_live{0};
// Temporaries being created and not yet registered. The creating thread blocks the signals, but
// another thread (a reader, a batch job) may take one meanwhile: its handler waits for them.
std::atomic<int> g_creating{0};

void wait_for_creations() noexcept {
    const timespec ms{0, 1000000};
    for (int i = 0; i < 500 && g_creating.load() > 0; ++i) ::nanosleep(&ms, nullptr);  // async-signal-safe
}

extern "C" void on_fatal_signal(int sig) {
    wait_for_creations();
    remove_live_temporaries();
    // Default disposition again and re-raised: the process ends as killed by `sig` (exit 130 in a
    // shell for SIGINT), as it would have without kneeimu's temporaries.
    ::signal(sig, SIG_DFL);
    ::raise(sig);
}

void install_handlers_once() {
    static std::once_flag once;
    std::call_once(once, [] {
        for (int sig : {SIGINT, SIGTERM, SIGHUP}) {
            struct sigaction old {};
            if (::sigaction(sig, nullptr, &old) != 0) continue;
            // A command with its own handler (stream, batch) keeps it; ignored signals stay ignored.
            if (!(old.sa_flags & SA_SIGINFO) && old.sa_handler == SIG_DFL) {
                struct sigaction sa {};
                sa.sa_handler = on_fatal_signal;
                sigemptyset(&sa.sa_mask);
                ::sigaction(sig, &sa, nullptr);
            }
        }
        // A write past the file-size limit (`ulimit -f`) would kill the process by SIGXFSZ with its
        // temporary left behind; ignored, the write fails with EFBIG and the usual "write failed"
        // error removes the temporary (test_filesystem).
        struct sigaction old {};
        if (::sigaction(SIGXFSZ, nullptr, &old) == 0 && !(old.sa_flags & SA_SIGINFO) && old.sa_handler == SIG_DFL)
            ::signal(SIGXFSZ, SIG_IGN);
    });
}

}  // namespace

int register_temporary(const std::string& path) {
    install_handlers_once();
    if (path.size() >= PATH_MAX) return -1;
    for (int i = 0; i < kSlots; ++i) {
        int expected = 0;
        if (!g_slots[i].state.compare_exchange_strong(expected, 1)) continue;
        std::memcpy(g_slots[i].path, path.c_str(), path.size() + 1);
        g_slots[i].state.store(2, std::memory_order_release);
        g_live.fetch_add(1);
        return i;
    }
    return -1;
}

void unregister_temporary(int slot) {
    if (slot < 0 || slot >= kSlots) return;
    int expected = 2;
    if (g_slots[slot].state.compare_exchange_strong(expected, 1)) {
        g_slots[slot].state.store(0, std::memory_order_release);
        g_live.fetch_sub(1);
    }
}

void remove_live_temporaries() noexcept {
    for (auto& s : g_slots)
        if (s.state.load(std::memory_order_acquire) == 2) ::unlink(s.path);  // async-signal-safe
}

int live_temporary_count() noexcept { return g_live.load(); }

// ---- What may be replaced ---------------------------------------------------------------------

std::string replace_refusal(bool exists, mode_t st_mode, bool user_may_write) {
    if (!exists) return {};
    if (S_ISDIR(st_mode)) return "is a directory, not a file to write";
    if (S_ISLNK(st_mode))
        return "is a symbolic link: kneeimu does not replace links (give the path of a regular file, or remove the "
               "link)";
    if (S_ISCHR(st_mode)) return "is a character device, not a regular file: kneeimu does not replace it";
    if (S_ISBLK(st_mode)) return "is a block device, not a regular file: kneeimu does not replace it";
    if (S_ISFIFO(st_mode)) return "is a FIFO (named pipe), not a regular file: kneeimu does not replace it";
    if (S_ISSOCK(st_mode)) return "is a socket, not a regular file: kneeimu does not replace it";
    if (!S_ISREG(st_mode)) return "is not a regular file: kneeimu does not replace it";
    if (!user_may_write) return "is read-only (no write permission): kneeimu does not replace it";
    return {};
}

namespace {

struct Existing {
    bool exists = false;
    struct stat st {};
};

Existing inspect(const std::string& path) {
    Existing e;
    e.exists = ::lstat(path.c_str(), &e.st) == 0;
    if (!e.exists && errno != ENOENT && errno != ENOTDIR)
        throw Error(path, fmt::format("cannot write: {}", std::strerror(errno)));
    return e;
}

void check(const std::string& path, const Existing& e) {
    const bool writable = e.exists && ::faccessat(AT_FDCWD, path.c_str(), W_OK, AT_EACCESS) == 0;
    const std::string why = replace_refusal(e.exists, e.st.st_mode, writable);
    if (!why.empty()) throw Error(path, why);
}

/// The process's umask, read without changing it (umask(2) sets it, which races with other
/// threads creating files).
mode_t current_umask() {
    static const mode_t mask = [] {
        std::ifstream f("/proc/self/status");
        for (std::string line; std::getline(f, line);)
            if (line.rfind("Umask:", 0) == 0) return static_cast<mode_t>(std::stoul(line.substr(6), nullptr, 8));
        const mode_t m = ::umask(022);
        ::umask(m);
        return m;
    }();
    return mask;
}

std::string dir_of(const std::string& path) {
    const fs::path d = fs::path(path).parent_path();
    return d.empty() ? std::string(".") : d.string();
}

std::string create_failure(const std::string& dir, int err) {
    if (err == ENOENT) return fmt::format("cannot write: the folder {} does not exist", dir);
    if (err == EACCES) return fmt::format("cannot write: no permission to create files in {}", dir);
    if (err == ENOTDIR) return fmt::format("cannot write: {} is not a folder", dir);
    return fmt::format("cannot write: {}", std::strerror(err));
}

/// A unique unused name in `dir` that a hard link to `target` was made under ("" if the file
/// system has no hard links: then no backup).
std::string link_backup(const std::string& target) {
    static std::atomic<unsigned> counter{0};
    static const unsigned seed = std::random_device{}();
    const std::string dir = dir_of(target);
    for (int attempt = 0; attempt < 100; ++attempt) {
        const std::string b = fmt::format("{}/.kneeimu-{:x}{:x}{:x}", dir, ::getpid(), seed, counter++);
        if (::link(target.c_str(), b.c_str()) == 0) return b;
        if (errno != EEXIST) return {};
    }
    return {};
}

/// Blocks the termination signals in this thread while the renames run, so that a Ctrl-C cannot
/// leave half of a command's outputs renamed.
class SignalBlock {
public:
    SignalBlock() {
        sigset_t s;
        sigemptyset(&s);
        for (int sig : {SIGINT, SIGTERM, SIGHUP}) sigaddset(&s, sig);
        ::pthread_sigmask(SIG_BLOCK, &s, &old_);
    }
    ~SignalBlock() { ::pthread_sigmask(SIG_SETMASK, &old_, nullptr); }

private:
    sigset_t old_;
};

}  // namespace

void check_replaceable(const std::string& path) { check(path, inspect(path)); }

bool same_file(const std::string& a, const std::string& b) {
    if (a.empty() || b.empty()) return false;
    std::error_code ea, eb;
    const fs::path ca = fs::weakly_canonical(a, ea), cb = fs::weakly_canonical(b, eb);
    if (!ea && !eb && ca == cb) return true;
    struct stat sa {}, sb {};
    return ::stat(a.c_str(), &sa) == 0 && ::stat(b.c_str(), &sb) == 0 && sa.st_dev == sb.st_dev &&
           sa.st_ino == sb.st_ino;  // hard links, or the same file by another route
}

void check_distinct_outputs(const std::vector<std::string>& paths) {
    for (std::size_t i = 0; i < paths.size(); ++i)
        for (std::size_t k = i + 1; k < paths.size(); ++k)
            if (same_file(paths[i], paths[k]))
                throw Error(paths[k], paths[k] == paths[i]
                                          ? std::string("given for two outputs: one would overwrite the other")
                                          : fmt::format("is the same file as the output {}: one would overwrite the other",
                                                        paths[i]));
}

// ---- Staging and commit -------------------------------------------------------------------------

StagedOutputs::~StagedOutputs() {
    for (const auto& e : entries_) {
        ::unlink(e.tmp.c_str());
        unregister_temporary(e.slot);
    }
}

int StagedOutputs::open_temporary(const std::string& path, mode_t& mode) {
    const Existing old = inspect(path);
    check(path, old);
    const std::string dir = dir_of(path);
    std::string name = dir + "/.kneeimu-XXXXXX";
    // The handlers before the first temporary exists: a signal that another thread takes while this
    // one installs them would end the process by default (no handler yet to wait for g_creating)
    // and leave the temporary behind.
    install_handlers_once();
    // No signal between creating the temporary and registering it: it would be left behind (this
    // thread's are blocked; a handler on another thread waits for g_creating).
    sigset_t block, old_mask;
    sigemptyset(&block);
    for (int sig : {SIGINT, SIGTERM, SIGHUP}) sigaddset(&block, sig);
    ::pthread_sigmask(SIG_BLOCK, &block, &old_mask);
    g_creating.fetch_add(1);
    const int fd = ::mkstemp(name.data());
    const int err = errno;
    const auto slot = fd >= 0 ? register_temporary(name) : decltype(register_temporary(name)){};
    g_creating.fetch_sub(1);
    ::pthread_sigmask(SIG_SETMASK, &old_mask, nullptr);
    if (fd < 0) throw Error(path, create_failure(dir, err));
    Entry e{path, name, slot};
    entries_.push_back(e);
    // A replaced file keeps its mode (and owner and group where allowed); a new one gets the
    // default mode under the umask (mkstemp makes 0600).
    mode = old.exists ? (old.st.st_mode & 07777) : (0666 & ~current_umask());
    ::fchmod(fd, mode);
    if (old.exists && ::fchown(fd, old.st.st_uid, old.st.st_gid) != 0) {
        // Not the owner (and not root): the file becomes ours, as any editor's save would.
    }
    return fd;
}

std::string StagedOutputs::staged_path(const std::string& path) const {
    for (const auto& e : entries_)
        if (e.path == path) return e.tmp;
    return {};
}

std::string StagedOutputs::stage_file(const std::string& path,
                                      const std::function<void(const std::string& tmp)>& write_file) {
    mode_t mode = 0;
    ::close(open_temporary(path, mode));
    const std::string tmp = entries_.back().tmp;
    write_file(tmp);
    ::chmod(tmp.c_str(), mode);  // the writer may have made a new file with its own mode
    return tmp;
}

std::string StagedOutputs::stage(const std::string& path, const std::function<void(std::ostream&)>& write) {
    mode_t mode = 0;
    const int fd = open_temporary(path, mode);
    const std::string name = entries_.back().tmp;
    {
        __gnu_cxx::stdio_filebuf<char> buf(fd, std::ios::out | std::ios::binary, 1 << 16);
        std::ostream out(&buf);
        errno = 0;
        write(out);  // may throw: the destructor removes the temporary
        out.flush();
        const int err = errno;
        if (!out || buf.close() == nullptr)
            throw Error(path, fmt::format("write failed: {}", err ? std::strerror(err) : "disk full?"));
    }
    return name;
}

void StagedOutputs::commit() {
    for (const auto& e : entries_) check_replaceable(e.path);  // still what it was when staged
    SignalBlock block;
    // With several outputs, a hard link of each previous file lets a failed rename be undone.
    std::vector<std::string> backups(entries_.size());
    if (entries_.size() > 1)
        for (std::size_t i = 0; i < entries_.size(); ++i)
            if (::access(entries_[i].path.c_str(), F_OK) == 0) backups[i] = link_backup(entries_[i].path);
    for (std::size_t i = 0; i < entries_.size(); ++i) {
        if (::rename(entries_[i].tmp.c_str(), entries_[i].path.c_str()) == 0) continue;
        const int err = errno;
        for (std::size_t k = 0; k < i; ++k) {
            if (!backups[k].empty()) ::rename(backups[k].c_str(), entries_[k].path.c_str());
            else ::unlink(entries_[k].path.c_str());
        }
        for (const auto& b : backups)
            if (!b.empty()) ::unlink(b.c_str());
        throw Error(entries_[i].path, fmt::format("cannot write: {}", std::strerror(err)));
    }
    for (const auto& b : backups)
        if (!b.empty()) ::unlink(b.c_str());
    for (auto& e : entries_) unregister_temporary(e.slot);
    entries_.clear();
}

void write_all_atomically(const std::vector<OutputFile>& outputs) {
    std::vector<std::string> paths;
    for (const auto& o : outputs) paths.push_back(o.path);
    check_distinct_outputs(paths);
    for (const auto& p : paths) check_replaceable(p);  // before anything is written
    StagedOutputs staged;
    for (const auto& o : outputs) staged.stage(o.path, o.write);
    staged.commit();
}

void write_atomically(const std::string& path, const std::function<void(std::ostream&)>& write) {
    write_all_atomically({{path, write}});
}

}  // namespace kneeimu::detail
