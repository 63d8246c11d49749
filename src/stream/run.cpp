// Stream stage, the runner: `kneeimu stream` from stdin to the output (docs/stream.md).
#include <fcntl.h>
#include <poll.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstring>
#include <filesystem>
#include <iterator>
#include <memory>
#include <optional>
#include <string>

#include <fmt/format.h>

#include "kneeimu/error.hpp"
#include "kneeimu/gait.hpp"
#include "kneeimu/stream.hpp"

namespace kneeimu {
namespace {

// ---- Operating-system edges ------------------------------------------------------------------

// SIGINT/SIGTERM: the handler only writes a byte to a pipe the main loop polls (race-free).
volatile std::sig_atomic_t g_stop = 0;
int g_stop_pipe[2] = {-1, -1};

extern "C" void on_stop_signal(int) {
    g_stop = 1;
    if (g_stop_pipe[1] >= 0) {
        const char c = 1;
        [[maybe_unused]] const auto n = ::write(g_stop_pipe[1], &c, 1);
    }
}

void install_signal_handlers() {
    if (g_stop_pipe[0] < 0 && ::pipe(g_stop_pipe) != 0) throw Error("stream", "cannot create the signal pipe");
    for (int fd : g_stop_pipe) ::fcntl(fd, F_SETFL, ::fcntl(fd, F_GETFL) | O_NONBLOCK);
    struct sigaction sa {};
    sa.sa_handler = on_stop_signal;
    sigemptyset(&sa.sa_mask);
    sa.sa_flags = 0;  // no SA_RESTART: a blocking call returns EINTR
    ::sigaction(SIGINT, &sa, nullptr);
    ::sigaction(SIGTERM, &sa, nullptr);
    std::signal(SIGPIPE, SIG_IGN);  // a closed stdout ends the stream (EPIPE), not the process
}

// Writes everything; false when the reader is gone (EPIPE: a closed pipe ends the stream
// quietly). Any other write error (a full disk, /dev/full) is an error naming the output.
bool write_all(int fd, std::string& buf, const std::string& name) {
    std::size_t off = 0;
    while (off < buf.size()) {
        const auto n = ::write(fd, buf.data() + off, buf.size() - off);
        if (n < 0) {
            if (errno == EINTR) continue;
            const int e = errno;
            buf.clear();
            if (e == EPIPE) return false;
            throw Error(name, fmt::format("write error: {}", std::strerror(e)));
        }
        off += static_cast<std::size_t>(n);
    }
    buf.clear();
    return true;
}

// The -o angle output, opened before any input is read (an unwritable output is reported at
// once, not after the calibration seconds). Written as it is produced, not via a temporary
// file: a live session's output is read while it grows, and what was written stays on a stop.
// An existing output must be a writable regular file and not the input on stdin.
int open_output(const std::string& path) {
    struct stat st {};
    if (::stat(path.c_str(), &st) == 0) {
        if (!S_ISREG(st.st_mode)) throw Error(path, "exists and is not a regular file: give another -o");
        struct stat in {};
        if (::fstat(STDIN_FILENO, &in) == 0 && in.st_dev == st.st_dev && in.st_ino == st.st_ino)
            throw Error(path, "the output would overwrite the input on stdin");
    }
    const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0666);
    if (fd < 0) throw Error(path, fmt::format("cannot write the output: {}", std::strerror(errno)));
    return fd;
}

// --save-calibration is written after the calibration seconds: check now that it can be.
void check_writable_later(const std::string& path) {
    namespace fs = std::filesystem;
    std::error_code ec;
    const fs::path p(path);
    const fs::path dir = p.parent_path().empty() ? fs::path(".") : p.parent_path();
    if (fs::is_directory(p, ec)) throw Error(path, "is a directory: give a file name for the calibration");
    if (!fs::is_directory(dir, ec)) throw Error(path, "cannot write the calibration: its folder does not exist");
    if (::access(dir.c_str(), W_OK) != 0)
        throw Error(path, fmt::format("cannot write the calibration: {}", std::strerror(errno)));
    struct stat st {};
    if (::stat(path.c_str(), &st) == 0 && (!S_ISREG(st.st_mode) || ::access(path.c_str(), W_OK) != 0))
        throw Error(path, "exists and is not a writable regular file: give another --save-calibration");
}

// ---- Messages --------------------------------------------------------------------------------

// One message per bad line on stderr, rate-limited: the first 20, then one a second.
class BadLineReporter {
public:
    void report(std::uint64_t line_no, LineStatus st, const std::string& detail = {}) {
        ++total_;
        const auto now = std::chrono::steady_clock::now();
        if (total_ <= 20 || now - last_ >= std::chrono::seconds(1)) {
            if (suppressed_ > 0) {
                fmt::print(stderr, "kneeimu: stream: {} more bad line(s) not shown\n", suppressed_);
                suppressed_ = 0;
            }
            fmt::print(stderr, "kneeimu: stream: <stdin>:{}: {}{}: flagged\n", line_no, to_string(st), detail);
            if (total_ == 20) fmt::print(stderr, "kneeimu: stream: further bad lines: one message a second\n");
            last_ = now;
        } else {
            ++suppressed_;
        }
    }
    void finish() {
        if (suppressed_ > 0) fmt::print(stderr, "kneeimu: stream: {} more bad line(s) not shown\n", suppressed_);
        suppressed_ = 0;
    }

private:
    std::uint64_t total_ = 0, suppressed_ = 0;
    std::chrono::steady_clock::time_point last_{};
};

// An Xsens MT Manager text export piped in: its `//` header or its tab-separated PacketCounter
// header. Said once, with the first bad line, since every line of it will be bad.
bool looks_like_xsens_text(std::string_view line) {
    return line.substr(0, 2) == "//" ||
           (line.find("PacketCounter") != std::string_view::npos && line.find('\t') != std::string_view::npos);
}

// A range check naming the option (issue 18: every numeric option has a documented range).
void check_range(const char* option, double v, double lo, double hi, const char* unit) {
    if (!(v >= lo && v <= hi))
        throw UsageError(option, fmt::format("{} {} is outside the plausible range [{:g}, {:g}] {}", v, unit, lo, hi, unit));
}

void append_events(std::string& out, const std::vector<GaitEvent>& events) {
    for (const GaitEvent& e : events) {
        if (e.type == GaitEventType::MidSwing) continue;
        fmt::format_to(std::back_inserter(out), "#event,{},{:.4f}\n", to_string(e.type), e.time_s);
    }
}

// ---- The steps of a run ----------------------------------------------------------------------

// The assembler's settings: the rate from --rate, else the calibration's.
StreamOptions resolve_stream_options(const StreamRunOptions& a, const std::optional<Calibration>& cal) {
    StreamOptions so;
    so.rate_hz = a.rate_hz > 0 ? a.rate_hz : (cal ? cal->rate_hz : 0.0);
    if (!(so.rate_hz > 0)) {
        if (!cal) throw UsageError("--rate", "--rate is needed with --calibrate-seconds");
        throw Error("--rate", "the calibration does not state its rate: give --rate");
    }
    // The calibration's own rate is used as the stream's: in the stream's range (a rate_hz of
    // 1e9 would make every lost sample millions of bridged ones).
    if (a.rate_hz <= 0 && !(so.rate_hz >= kStreamMinRateHz && so.rate_hz <= kStreamMaxRateHz))
        throw Error(a.calibration_path, fmt::format("rate_hz {:g} is outside [{:g}, {:g}] Hz: a wrong calibration "
                                                    "file? (or give --rate)",
                                                    so.rate_hz, kStreamMinRateHz, kStreamMaxRateHz));
    if (cal && a.rate_hz > 0 && cal->rate_hz > 0 && std::abs(a.rate_hz - cal->rate_hz) > 0.01 * cal->rate_hz) {
        fmt::print(stderr, "kneeimu: note: stream at {:.1f} Hz, calibration recorded at {:.1f} Hz\n", a.rate_hz,
                   cal->rate_hz);
    }
    so.max_gap_s = a.max_gap_s;
    so.reorder_window = a.reorder_window;
    return so;
}

// Which first field is which sensor: --thigh-id/--shank-id (checked against the calibration),
// else the calibration's record of its devices, else the ids in its sources' file names.
SensorIds resolve_sensor_ids(const StreamRunOptions& a, const std::optional<Calibration>& cal) {
    SensorIds ids{a.thigh_id, a.shank_id};
    if (!cal) return ids;
    if (!ids.thigh.empty() || !ids.shank.empty()) {
        check_calibration_matches(*cal, {"--thigh-id", ids.thigh, 0.0}, {"--shank-id", ids.shank, 0.0},
                                  a.calibration_path, a.force);
        return ids;
    }
    if (!cal->thigh_sensor.device_id.empty() && !cal->shank_sensor.device_id.empty())
        return {cal->thigh_sensor.device_id, cal->shank_sensor.device_id};
    return sensor_ids_from_sources(cal->sources);
}

// One session: sink, assembler, output and the read loop. Everything is allocated here,
// before the first sample.
class StreamSession {
public:
    explicit StreamSession(const StreamRunOptions& a) : a_(a) {
        columns_ = a.columns == "full" ? StreamColumns::Full : StreamColumns::Basic;
        interleaved_ = a.format == "xsens-interleaved";
        if (!a.calibration_path.empty()) cal_ = load_calibration(a.calibration_path);
        so_ = resolve_stream_options(a, cal_);
        out_.reserve(1 << 20);
        make_sink();
        if (interleaved_)
            assembler_ = std::make_unique<InterleavedStreamAssembler>(so_, resolve_sensor_ids(a, cal_), *sink_);
        else
            assembler_ = std::make_unique<CsvStreamAssembler>(so_, *sink_);
        // The output is opened before the first input line: an unwritable -o is reported now
        // (after every other check, so a refused command leaves no empty output).
        out_name_ = a.output_path.empty() ? std::string("<stdout>") : a.output_path;
        out_fd_ = a.output_path.empty() ? STDOUT_FILENO : open_output(a.output_path);
    }
    ~StreamSession() {
        if (out_fd_ >= 0 && out_fd_ != STDOUT_FILENO) ::close(out_fd_);
    }
    StreamSession(const StreamSession&) = delete;
    StreamSession& operator=(const StreamSession&) = delete;

    void run() {
        install_signal_handlers();
        out_.append(columns_ == StreamColumns::Full ? kStreamFullOutputHeader : kStreamOutputHeader);
        out_.push_back('\n');
        out_ok_ = flush();
        lines_out_ = 0;  // the header not counted
        read_until_end();
        process(eof_);  // the complete lines already read (also on a signal)
        reporter_.finish();
        if (g_stop && calibrator_ && !calibrator_->calibration()) {
            // Nothing was written but the header: say so, not the buffered samples as "out".
            fmt::print(stderr,
                       "kneeimu: stream: stopped by a signal after {} of the {} samples --calibrate-seconds waits "
                       "for: nothing calibrated, no angle lines written ({} bad line(s))\n",
                       calibrator_->buffered(), calibrator_->needed(), assembler_->counts().bad_lines);
            return;
        }
        if (out_ok_) finish();
        summary();
    }

private:
    // The angle writer, or the calibrator that makes one after --calibrate-seconds; --events:
    // the gait stage's online detector on the live angle (its lines start with '#').
    void make_sink() {
        StreamSampleHook hook;
        if (a_.events) {
            detector_.emplace(so_.rate_hz);
            hook = [this](const GridSample& s, const KneeAngleSample& k) {
                if (s.restart) detector_->reset();
                append_events(out_, detector_->update(s.time_s, k.shank_rate_rad_s, k.fused_rad));
            };
        }
        if (cal_) {
            // Interleaved lines carry device ids, matched to the calibration's (resolve_sensor_ids).
            auto w = std::make_unique<StreamAngleWriter>(*cal_, so_.rate_hz, a_.params, out_, columns_,
                                                         !interleaved_ && !a_.force);
            w->on_sample = hook;
            sink_ = std::move(w);
            return;
        }
        auto c = std::make_unique<StreamCalibrator>(a_.calibrate_s, so_.rate_hz, CalibrationOptions{}, a_.params,
                                                    out_, columns_);
        const std::string out_cal = a_.save_calibration_path;
        c->on_calibrated = [out_cal](const Calibration& made) {
            if (!out_cal.empty()) save_calibration(out_cal, made);
            fmt::print(stderr, "kneeimu: stream: calibrated on the first {} samples{}\n", made.quality.samples_total,
                       out_cal.empty() ? "" : ", written to " + out_cal);
        };
        c->on_sample = hook;
        calibrator_ = c.get();
        sink_ = std::move(c);
    }

    bool flush() {
        lines_out_ += static_cast<std::uint64_t>(std::count(out_.begin(), out_.end(), '\n'));
        return write_all(out_fd_, out_, out_name_);
    }

    void report_deferred() {
        std::uint64_t late_line = 0;
        LineStatus late_st;
        if (assembler_->take_deferred(late_line, late_st)) reporter_.report(late_line, late_st);
    }

    // One bad line's message; a wrong field count says both counts (and names an Xsens text
    // export piped in, once).
    void report_bad(LineStatus st) {
        std::string detail;
        if (st == LineStatus::FieldCount) {
            detail = fmt::format(" (expected {}, got {})", assembler_->fields_expected(),
                                 assembler_->counts().last_fields);
            if (xsens_seen_ && !xsens_said_) {
                detail += "; this looks like an Xsens MT Manager text export: that is a file of one sensor, "
                          "not a stream format: give the files to `kneeimu angle --thigh FILE --shank FILE`, "
                          "or send --format csv or --format xsens-interleaved lines (docs/stream.md)";
                xsens_said_ = true;
            }
        }
        reporter_.report(line_no_, st, detail);
    }

    // The complete lines read so far; flushed before waiting for more input, so every sample's
    // line is out as soon as its input line has been read.
    void process(bool at_eof) {
        std::string_view line;
        while (out_ok_ && lines_.next(line, at_eof)) {
            // A UTF-8 BOM (Windows tools write one) before the first line: not part of its first field,
            // which it had made a bad number (the first sample NaN, flagged).
            if (++line_no_ == 1 && line.substr(0, 3) == "\xEF\xBB\xBF") line.remove_prefix(3);
            if (!xsens_seen_ && !interleaved_ && looks_like_xsens_text(line)) xsens_seen_ = true;
            LineStatus st = assembler_->push_line(line);
            if (lines_.truncated()) st = LineStatus::TooLong;
            report_deferred();
            if (st != LineStatus::Ok && st != LineStatus::Skip) report_bad(st);
            if (out_.size() > (1u << 16)) out_ok_ = flush();
        }
        if (out_ok_ && !out_.empty()) out_ok_ = flush();
    }

    void read_until_end() {
        while (out_ok_ && !g_stop && !eof_) {
            pollfd fds[2] = {{STDIN_FILENO, POLLIN, 0}, {g_stop_pipe[0], POLLIN, 0}};
            if (::poll(fds, 2, -1) < 0) {
                if (errno == EINTR) continue;
                throw Error("<stdin>", fmt::format("poll failed: {}", std::strerror(errno)));
            }
            if (g_stop) break;
            if (!(fds[0].revents & (POLLIN | POLLHUP | POLLERR))) continue;
            char* dst = lines_.write_ptr();  // compacts first: then write_space() is all that is free
            const auto n = ::read(STDIN_FILENO, dst, lines_.write_space());
            if (n < 0) {
                if (errno == EINTR || errno == EAGAIN) continue;
                throw Error("<stdin>", fmt::format("read failed: {}", std::strerror(errno)));
            }
            if (n == 0)
                eof_ = true;
            else
                lines_.commit(static_cast<std::size_t>(n));
            process(eof_);
        }
    }

    // End of input: what waits in the assembler, the detector's last events.
    void finish() {
        assembler_->finish();
        report_deferred();
        reporter_.finish();
        if (detector_) append_events(out_, detector_->finish());
        flush();
    }

    void summary() const {
        const StreamCounts& c = assembler_->counts();
        fmt::print(stderr,
                   "kneeimu: stream: {} lines out ({} samples, {} bridged), {} bad line(s), {} restart(s) after long "
                   "gaps{}\n",
                   lines_out_, c.samples, c.bridged, c.bad_lines, c.restarts,
                   g_stop ? "; stopped by a signal" : (out_ok_ ? "" : "; output closed"));
    }

    const StreamRunOptions& a_;
    StreamColumns columns_ = StreamColumns::Basic;
    bool interleaved_ = false;
    std::optional<Calibration> cal_;
    StreamOptions so_;
    std::string out_;
    std::optional<GaitEventDetector> detector_;
    std::unique_ptr<StreamSink> sink_;
    StreamCalibrator* calibrator_ = nullptr;
    std::unique_ptr<StreamAssembler> assembler_;
    std::string out_name_;
    int out_fd_ = -1;
    LineSplitter lines_;
    BadLineReporter reporter_;
    bool out_ok_ = true, eof_ = false, xsens_seen_ = false, xsens_said_ = false;
    std::uint64_t lines_out_ = 0, line_no_ = 0;
};

}  // namespace

// Command-line errors (UsageError, exit 2), before anything is read.
void check_stream_options(const StreamRunOptions& a) {
    if (a.format != "xsens-interleaved" && a.format != "csv")
        throw UsageError("--format", fmt::format("unknown format '{}' (csv | xsens-interleaved)", a.format));
    if (a.columns != "basic" && a.columns != "full")
        throw UsageError("--columns", fmt::format("unknown value '{}' (basic | full)", a.columns));
    if (a.calibration_path.empty() == (a.calibrate_s <= 0))
        throw UsageError("stream", "give either --calibration FILE or --calibrate-seconds N");
    // Every numeric option in its documented range (docs/stream.md), before anything is read.
    if (a.rate_hz != 0) check_range("--rate", a.rate_hz, kStreamMinRateHz, kStreamMaxRateHz, "Hz");
    if (a.calibrate_s != 0)
        check_range("--calibrate-seconds", a.calibrate_s, kStreamMinCalibrateS, kStreamMaxCalibrateS, "s");
    check_range("--max-gap", a.max_gap_s, 0.0, kStreamMaxGapS, "s");
    check_range("--time-constant", a.params.fusion_time_constant_s, 0.0, 100.0, "s");
    if (a.reorder_window < 1 || a.reorder_window > 1024)
        throw UsageError("--window",
                         fmt::format("{} packets is outside the plausible range [1, 1024] packets", a.reorder_window));
    if (!a.save_calibration_path.empty() && a.calibrate_s <= 0)
        throw UsageError("--save-calibration", "is only for --calibrate-seconds");
    if (!a.output_path.empty() && std::filesystem::path(a.output_path).extension() == ".json")
        throw UsageError(a.output_path, "-o is the angle output (CSV lines); write the calibration made by "
                                        "--calibrate-seconds with --save-calibration FILE");
}

void run_stream(const StreamRunOptions& a) {
    check_stream_options(a);
    if (!a.save_calibration_path.empty()) check_writable_later(a.save_calibration_path);
    StreamSession session(a);
    session.run();
}

}  // namespace kneeimu
