// Outputs are written to a temporary file beside the target, then renamed, so a
// failure never leaves a half-written or half-overwritten file (docs/security-files.md).
#pragma once

// Used by the stages (detail::write_atomically) and by the command line (several outputs of one
// command, the batch's trial folders, signal cleanup); public so that apps/ can include it.

#include <sys/types.h>

#include <functional>
#include <ostream>
#include <string>
#include <vector>

namespace kneeimu::detail {

/// Calls `write` with a stream on a temporary file beside `path` (.kneeimu-XXXXXX in the same
/// folder: a short name, so any valid file name can be written), then renames it to `path`. On
/// any failure the temporary file is removed and kneeimu::Error is thrown naming `path`. What may
/// be replaced: see check_replaceable.
void write_atomically(const std::string& path, const std::function<void(std::ostream&)>& write);

/// One output of a command that has several.
struct OutputFile {
    std::string path;
    std::function<void(std::ostream&)> write;
};

/// A command's outputs committed together: every file is written to its temporary first; only
/// when all of them were written are they renamed into place. On any failure nothing at the
/// target paths has changed and every temporary file is removed. Two outputs naming the same
/// file are an error before anything is written.
void write_all_atomically(const std::vector<OutputFile>& outputs);

/// Temporaries staged one by one (each readable at temp_path() until commit), renamed together
/// by commit(); the destructor removes whatever was not committed. For a writer that reads its
/// own output back before the rest is written (batch: gait from the angles.csv just written).
class StagedOutputs {
public:
    StagedOutputs() = default;
    StagedOutputs(const StagedOutputs&) = delete;
    StagedOutputs& operator=(const StagedOutputs&) = delete;
    ~StagedOutputs();
    /// Checks `path` may be written and writes its temporary; returns the temporary's path.
    std::string stage(const std::string& path, const std::function<void(std::ostream&)>& write);
    /// As stage, for a writer that makes a whole file itself: `write_file` is given the
    /// temporary's path and replaces it (e.g. with its own atomic write, or a copy).
    std::string stage_file(const std::string& path, const std::function<void(const std::string& tmp)>& write_file);
    /// The temporary staged for `path` (as given to stage), empty when there is none: for a
    /// writer that reads a staged output back (batch's report from its calibration.json).
    std::string staged_path(const std::string& path) const;
    /// Renames every temporary to its target; if one rename fails, the targets already renamed
    /// are restored (from a hard link kept of each previous file) and kneeimu::Error is thrown.
    void commit();

private:
    /// Checks `path`, creates and registers its temporary; returns the descriptor and the mode
    /// the result gets (the replaced file's, or the default under the umask).
    int open_temporary(const std::string& path, mode_t& mode);
    struct Entry {
        std::string path, tmp;
        int slot = -1;  ///< in the signal-cleanup registry
    };
    std::vector<Entry> entries_;
};

/// What may be at an output path before kneeimu replaces it: nothing, or a regular file the user
/// may write. Returns the reason to refuse (empty: may be written). `exists`: something is at the
/// path (lstat succeeded); `st_mode`: its lstat mode; `user_may_write`: access(W_OK) for the
/// effective user. Separate from the file system so that it is testable as root.
std::string replace_refusal(bool exists, mode_t st_mode, bool user_may_write);

/// replace_refusal applied to what is at `path` now; throws kneeimu::Error naming `path`.
void check_replaceable(const std::string& path);

/// Throws kneeimu::Error when two of `paths` are the same file (by path after resolving links
/// and "..", and by inode where they exist): one output would overwrite another.
void check_distinct_outputs(const std::vector<std::string>& paths);

/// True when `a` and `b` name the same file: weakly_canonical paths equal, or the same inode.
bool same_file(const std::string& a, const std::string& b);

// ---- Temporaries removed on SIGINT/SIGTERM/SIGHUP ----------------------------------------------

/// Registers a live temporary file (returns its slot, or -1 when the registry is full: then it
/// is only removed by the normal error path). On the first registration, handlers are installed
/// for SIGINT, SIGTERM and SIGHUP where their disposition is still the default: they unlink the
/// registered files and re-raise the signal (so the exit status still says "killed by SIGINT").
int register_temporary(const std::string& path);
void unregister_temporary(int slot);
/// Unlinks every registered temporary; async-signal-safe, for a command's own signal handler
/// (a command that installs its own handler before writing keeps it: see register_temporary).
void remove_live_temporaries() noexcept;
/// Number of temporaries registered now (tests).
int live_temporary_count() noexcept;

}  // namespace kneeimu::detail
