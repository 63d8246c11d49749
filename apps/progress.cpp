// The command line's progress line (progress.hpp).
#include "progress.hpp"

#include <chrono>
#include <cstdio>

#include <unistd.h>

#include <fmt/format.h>

namespace kneeimu::cli {
namespace {
constexpr auto kInterval = std::chrono::seconds(1);
constexpr const char* kEraseLine = "\r\033[K";  // back to column 0, erase to the end of the line
}  // namespace

TerminalProgress::TerminalProgress(std::string command) : command_(std::move(command)) {
    if (::isatty(STDERR_FILENO)) thread_ = std::thread([this] { run(); });
}

TerminalProgress::~TerminalProgress() { stop(); }

void TerminalProgress::set(std::string doing) {
    if (!thread_.joinable()) return;
    std::lock_guard lock(m_);
    doing_ = std::move(doing);
}

void TerminalProgress::stop() {
    if (!thread_.joinable()) return;
    {
        std::lock_guard lock(m_);
        stop_ = true;
    }
    cv_.notify_all();
    thread_.join();
    if (shown_) {
        std::fputs(kEraseLine, stderr);
        std::fflush(stderr);
    }
}

void TerminalProgress::run() {
    const auto start = std::chrono::steady_clock::now();
    std::unique_lock lock(m_);
    for (auto next = start + kInterval; !cv_.wait_until(lock, next, [this] { return stop_; }); next += kInterval) {
        const auto s = std::chrono::duration_cast<std::chrono::seconds>(std::chrono::steady_clock::now() - start);
        fmt::print(stderr, "\rkneeimu {}: {}, {} s\033[K", command_, doing_.empty() ? "working" : doing_, s.count());
        std::fflush(stderr);
        shown_ = true;
    }
}

}  // namespace kneeimu::cli
