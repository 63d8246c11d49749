// kneeimu stream: the knee angle live, from samples on stdin to lines on stdout (docs/stream.md).
#include <cerrno>
#include <chrono>
#include <csignal>
#include <cmath>
#include <cstring>
#include <iterator>
#include <memory>
#include <optional>
#include <string>

#include <fcntl.h>
#include <poll.h>
#include <unistd.h>

#include <fmt/format.h>

#include "cli.hpp"
#include "kneeimu/error.hpp"
#include "kneeimu/gait.hpp"
#include "kneeimu/stream.hpp"

namespace kneeimu::cli {
namespace {

struct StreamArgs {
    std::string cal_path, out_cal, format = "csv", thigh_id, shank_id;
    double rate_hz = 0.0;
    double calibrate_s = 0.0;
    double max_gap_s = StreamOptions{}.max_gap_s;
    std::size_t window = StreamOptions{}.reorder_window;
    KneeAngleParams params;
    bool events = false;
};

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
    if (::pipe(g_stop_pipe) != 0) throw Error("stream", "cannot create the signal pipe");
    for (int fd : g_stop_pipe) ::fcntl(fd, F_SETFL, ::fcntl(fd, F_GETFL) | O_NONBLOCK);
    struct sigaction sa {};
    sa.sa_handler = on_stop_signal;
    sigemptyset(&sa.sa_mask);
    sa.sa_flags = 0;  // no SA_RESTART: a blocking call returns EINTR
    ::sigaction(SIGINT, &sa, nullptr);
    ::sigaction(SIGTERM, &sa, nullptr);
    std::signal(SIGPIPE, SIG_IGN);  // a closed stdout ends the stream (EPIPE), not the process
}

// Writes everything; false when stdout is gone.
bool write_all(int fd, std::string& buf) {
    std::size_t off = 0;
    while (off < buf.size()) {
        const auto n = ::write(fd, buf.data() + off, buf.size() - off);
        if (n < 0) {
            if (errno == EINTR) continue;
            buf.clear();
            return false;
        }
        off += static_cast<std::size_t>(n);
    }
    buf.clear();
    return true;
}

// One message per bad line on stderr, rate-limited: the first 20, then one a second.
class BadLineReporter {
public:
    void report(std::uint64_t line_no, LineStatus st) {
        ++total_;
        const auto now = std::chrono::steady_clock::now();
        if (total_ <= 20 || now - last_ >= std::chrono::seconds(1)) {
            if (suppressed_ > 0) {
                fmt::print(stderr, "kneeimu: stream: {} more bad line(s) not shown\n", suppressed_);
                suppressed_ = 0;
            }
            fmt::print(stderr, "kneeimu: stream: <stdin>:{}: {}: flagged\n", line_no, to_string(st));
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

void run_stream(const StreamArgs& a) {
    const bool interleaved = a.format == "xsens-interleaved";
    if (!interleaved && a.format != "csv") {
        throw Error("--format", fmt::format("unknown format '{}' (csv | xsens-interleaved)", a.format));
    }
    if (a.cal_path.empty() == (a.calibrate_s <= 0)) {
        throw Error("stream", "give either --calibration FILE or --calibrate-seconds N");
    }
    if (!a.out_cal.empty() && a.calibrate_s <= 0) throw Error("-o", "-o is only for --calibrate-seconds");
    if (!a.out_cal.empty()) check_output(a.out_cal, {a.cal_path});

    std::optional<Calibration> cal;
    if (!a.cal_path.empty()) cal = load_calibration(a.cal_path);
    StreamOptions so;
    so.rate_hz = a.rate_hz > 0 ? a.rate_hz : (cal ? cal->rate_hz : 0.0);
    if (!(so.rate_hz > 0)) {
        throw Error("--rate", cal ? "the calibration does not state its rate: give --rate"
                                  : "--rate is needed with --calibrate-seconds");
    }
    if (cal && a.rate_hz > 0 && cal->rate_hz > 0 && std::abs(a.rate_hz - cal->rate_hz) > 0.01 * cal->rate_hz) {
        fmt::print(stderr, "kneeimu: note: stream at {:.1f} Hz, calibration recorded at {:.1f} Hz\n", a.rate_hz,
                   cal->rate_hz);
    }
    so.max_gap_s = a.max_gap_s;
    so.reorder_window = a.window;

    // Everything is allocated here, before the first sample.
    std::string out;
    out.reserve(1 << 20);
    // --events: the gait stage's online detector on the live angle; its lines start with '#'.
    std::optional<GaitEventDetector> detector;
    StreamSampleHook hook;
    if (a.events) {
        detector.emplace(so.rate_hz);
        hook = [&detector, &out](const GridSample& s, const KneeAngleSample& k) {
            if (s.restart) detector->reset();
            for (const GaitEvent& e : detector->update(s.time_s, k.shank_rate_rad_s, k.fused_rad)) {
                if (e.type == GaitEventType::MidSwing) continue;
                fmt::format_to(std::back_inserter(out), "#event,{},{:.4f}\n", to_string(e.type), e.time_s);
            }
        };
    }
    std::unique_ptr<StreamSink> sink;
    StreamCalibrator* calibrator = nullptr;
    if (cal) {
        auto w = std::make_unique<StreamAngleWriter>(*cal, so.rate_hz, a.params, out);
        w->on_sample = hook;
        sink = std::move(w);
    } else {
        auto c = std::make_unique<StreamCalibrator>(a.calibrate_s, so.rate_hz, CalibrationOptions{}, a.params, out);
        const std::string out_cal = a.out_cal;
        c->on_calibrated = [out_cal](const Calibration& made) {
            if (!out_cal.empty()) save_calibration(out_cal, made);
            fmt::print(stderr, "kneeimu: stream: calibrated on the first {} samples{}\n", made.quality.samples_total,
                       out_cal.empty() ? "" : ", written to " + out_cal);
        };
        c->on_sample = hook;
        calibrator = c.get();
        sink = std::move(c);
    }
    std::unique_ptr<CsvStreamAssembler> csv;
    std::unique_ptr<InterleavedStreamAssembler> il;
    if (interleaved) {
        SensorIds ids{a.thigh_id, a.shank_id};
        if (ids.thigh.empty() && ids.shank.empty() && cal) ids = sensor_ids_from_sources(cal->sources);
        il = std::make_unique<InterleavedStreamAssembler>(so, ids, *sink);
    } else {
        csv = std::make_unique<CsvStreamAssembler>(so, *sink);
    }
    LineSplitter lines;
    BadLineReporter reporter;
    install_signal_handlers();

    out.append(kStreamOutputHeader);
    out.push_back('\n');
    bool out_ok = write_all(STDOUT_FILENO, out);
    std::uint64_t line_no = 0;
    bool eof = false;
    auto process = [&](bool at_eof) {
        std::string_view line;
        while (out_ok && lines.next(line, at_eof)) {
            ++line_no;
            LineStatus st = csv ? csv->push_line(line) : il->push_line(line);
            if (lines.truncated()) st = LineStatus::TooLong;
            if (st != LineStatus::Ok && st != LineStatus::Skip) reporter.report(line_no, st);
            if (out.size() > (1u << 16)) out_ok = write_all(STDOUT_FILENO, out);
        }
        // Flushed before waiting for more input: every sample's line is out as soon as its
        // input line has been read.
        if (out_ok && !out.empty()) out_ok = write_all(STDOUT_FILENO, out);
    };
    while (out_ok && !g_stop && !eof) {
        pollfd fds[2] = {{STDIN_FILENO, POLLIN, 0}, {g_stop_pipe[0], POLLIN, 0}};
        if (::poll(fds, 2, -1) < 0) {
            if (errno == EINTR) continue;
            throw Error("<stdin>", fmt::format("poll failed: {}", std::strerror(errno)));
        }
        if (g_stop) break;
        if (!(fds[0].revents & (POLLIN | POLLHUP | POLLERR))) continue;
        char* dst = lines.write_ptr();  // compacts first: then write_space() is all that is free
        const auto n = ::read(STDIN_FILENO, dst, lines.write_space());
        if (n < 0) {
            if (errno == EINTR || errno == EAGAIN) continue;
            throw Error("<stdin>", fmt::format("read failed: {}", std::strerror(errno)));
        }
        if (n == 0) {
            eof = true;
        } else {
            lines.commit(static_cast<std::size_t>(n));
        }
        process(eof);
    }
    process(eof);  // the complete lines already read (also on a signal)
    if (g_stop && calibrator && !calibrator->calibration()) {
        fmt::print(stderr, "kneeimu: stream: stopped by a signal before the calibration was complete\n");
    } else if (out_ok) {
        if (csv) csv->finish();
        else il->finish();
        if (detector) {
            for (const GaitEvent& e : detector->finish()) {
                if (e.type == GaitEventType::MidSwing) continue;
                fmt::format_to(std::back_inserter(out), "#event,{},{:.4f}\n", to_string(e.type), e.time_s);
            }
        }
        write_all(STDOUT_FILENO, out);
    }
    reporter.finish();
    const StreamCounts& c = csv ? csv->counts() : il->counts();
    fmt::print(stderr,
               "kneeimu: stream: {} samples out ({} bridged), {} bad line(s), {} restart(s) after long gaps{}\n",
               c.samples, c.bridged, c.bad_lines, c.restarts,
               g_stop ? "; stopped by a signal" : (out_ok ? "" : "; stdout closed"));
}

}  // namespace

void register_stream(CLI::App& app) {
    auto* cmd = app.add_subcommand("stream", "Knee angle live: samples on stdin, one angle line per sample on stdout");
    static StreamArgs a;
    cmd->add_option("--calibration", a.cal_path, "calibration.json from 'kneeimu calibrate'");
    cmd->add_option("--calibrate-seconds", a.calibrate_s,
                    "Calibrate on the first N seconds of the stream instead (needs --rate)")
        ->check(CLI::PositiveNumber);
    cmd->add_option("-o,--output", a.out_cal, "With --calibrate-seconds: calibration.json to write");
    cmd->add_option("--format", a.format, "csv | xsens-interleaved")->capture_default_str();
    cmd->add_option("--rate", a.rate_hz, "Sample rate [Hz] (default: the calibration's)")
        ->check(CLI::PositiveNumber);
    cmd->add_option("--max-gap", a.max_gap_s, "Longest gap bridged by interpolation [s]; longer gaps restart")
        ->capture_default_str()->check(CLI::NonNegativeNumber);
    cmd->add_option("--window", a.window, "xsens-interleaved: reorder window [packets]")
        ->capture_default_str()->check(CLI::Range(1, 1024));
    cmd->add_option("--thigh-id", a.thigh_id, "xsens-interleaved: the thigh sensor's id (first field)");
    cmd->add_option("--shank-id", a.shank_id, "xsens-interleaved: the shank sensor's id (first field)");
    cmd->add_option("--time-constant", a.params.fusion_time_constant_s, "Fusion time constant [s]")
        ->capture_default_str()->check(CLI::NonNegativeNumber);
    cmd->add_flag("--events", a.events,
                  "Also print gait events: '#event,heel_strike|toe_off,TIME_S' lines (delayed, see docs/stream.md)");
    cmd->callback([] { run_stream(a); });
}

}  // namespace kneeimu::cli
