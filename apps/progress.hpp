// Internal to the command line: a progress line for long single-file commands, on a terminal only.
#pragma once

#include <condition_variable>
#include <mutex>
#include <string>
#include <thread>

namespace kneeimu::cli {

/// "kneeimu COMMAND: DOING, N s" on stderr, rewritten in place (\r) once a second, only when stderr
/// is a terminal: a pipe, a file or a test's captured output never gets it. The first line comes
/// after a second, so a short command shows none. A thread of its own draws it, so a step that
/// blocks (a long read) still shows time passing. stop() (or the destructor, also when an error
/// unwinds) erases the line before anything else is printed.
class TerminalProgress {
public:
    explicit TerminalProgress(std::string command);
    ~TerminalProgress();
    TerminalProgress(const TerminalProgress&) = delete;
    TerminalProgress& operator=(const TerminalProgress&) = delete;

    void set(std::string doing);  ///< what is being done now (cheap: drawn at the next second)
    void stop();                  ///< ends the thread and erases the line

private:
    void run();

    std::string command_, doing_;
    std::mutex m_;
    std::condition_variable cv_;
    bool stop_ = false, shown_ = false;
    std::thread thread_;
};

}  // namespace kneeimu::cli
