// Angle stage: angles.csv written and read back (include/kneeimu/angles_csv.hpp).
#include "kneeimu/angles_csv.hpp"

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <condition_variable>
#include <exception>
#include <iterator>
#include <limits>
#include <mutex>
#include <thread>

#include <fmt/format.h>

#include "kneeimu/error.hpp"
#include "kneeimu/read.hpp"
#include "kneeimu/units.hpp"
#include "read/text_util.hpp"
#include "util/atomic_write.hpp"
#include "util/fixed_format.hpp"

namespace kneeimu {
namespace {

// What a pipe or FIFO may deliver (a regular file is read as it is, any size).
constexpr std::size_t kMaxPipedBytes = std::size_t{2} << 30;

}  // namespace

namespace {

// Rows are formatted into a block on the stack and appended to the output a block at a time.
class RowBlock {
public:
    explicit RowBlock(std::string& out) : out_(out) {}
    ~RowBlock() { flush(); }
    RowBlock(const RowBlock&) = delete;
    RowBlock& operator=(const RowBlock&) = delete;

    // Room for one more row: 5 numbers, 6 separators, a flag byte.
    void make_room() {
        if (p_ > block_ + sizeof block_ - (5 * detail::kFixedRoom + 16)) flush();
    }
    template <int Digits>
    void number(double v) {
        if (char* end = detail::put_fixed<Digits>(p_, v)) {
            p_ = end;
            return;
        }
        flush();  // the rare value only fmt writes exactly
        detail::append_fixed_by_fmt(out_, v, Digits);
    }
    void put(char c) { *p_++ = c; }
    void put_uint(unsigned n) { p_ = detail::put_uint(p_, n); }

private:
    void flush() {
        out_.append(block_, static_cast<std::size_t>(p_ - block_));
        p_ = block_;
    }
    std::string& out_;
    char block_[16384];
    char* p_ = block_;
};

}  // namespace

void append_angles_csv_rows(std::string& buf, const AlignedSegment& segment,
                            const std::vector<KneeAngleSample>& angles, std::size_t begin, std::size_t end) {
    end = std::min(end, angles.size());
    // What fmt's "{:.4f},{:.4f},{:.4f},{:.4f},{:.3f},{}" wrote, through the fixed-point formatter
    // (byte-identical, pinned by test_angles_format); acc_only_deg is empty when undefined.
    buf.reserve(buf.size() + (end > begin ? end - begin : 0) * 48);
    RowBlock out(buf);
    for (std::size_t k = begin; k < end; ++k) {
        const auto& a = angles[k];
        out.make_room();
        out.number<4>(segment.time_s(k));
        out.put(',');
        out.number<4>(a.fused_rad * kDegPerRad);
        out.put(',');
        out.number<4>(a.gyr_rad * kDegPerRad);
        out.put(',');
        if (std::isfinite(a.acc_rad)) out.number<4>(a.acc_rad * kDegPerRad);
        out.put(',');
        out.number<3>(a.shank_rate_rad_s * kDegPerRad);
        out.put(',');
        out.put_uint(a.flags);
        out.put('\n');
    }
}

void write_angles_csv(std::ostream& out, const std::vector<AngleTrack>& tracks) {
    out << kAnglesCsvHeader;
    constexpr std::size_t kRows = 16384;  // written in pieces: the text is never held whole
    std::string buf;
    for (const auto& t : tracks) {
        for (std::size_t k = 0; k < t.angles.size(); k += kRows) {
            buf.clear();
            append_angles_csv_rows(buf, *t.segment, t.angles, k, k + kRows);
            out << buf;
        }
    }
}

void write_angles_csv(const std::string& path, const std::vector<AngleTrack>& tracks) {
    detail::write_atomically(path, [&](std::ostream& out) { write_angles_csv(out, tracks); });
}

namespace {

// The writing thread of write_angles_csv_overlapped and its bounded queue of chunks (as
// read_ahead's): 4 chunks go round, filled by add(), formatted and written by the thread.
class OverlappedRows final : public AnglesCsvRows {
public:
    explicit OverlappedRows(std::ostream& out) : out_(out) {
        for (auto& c : chunks_) free_.push_back(&c);
        thread_ = std::thread([this] { run(); });
    }
    // Without finish() (an error of produce): the thread stops without writing more.
    ~OverlappedRows() override {
        if (!thread_.joinable()) return;
        {
            std::lock_guard lock(m_);
            stop_ = true;
        }
        cv_.notify_all();
        thread_.join();
    }
    OverlappedRows(const OverlappedRows&) = delete;
    OverlappedRows& operator=(const OverlappedRows&) = delete;

    void add(const AlignedSegment& segment, const std::vector<KneeAngleSample>& angles) override {
        if (angles.empty()) return;
        Chunk* c = nullptr;
        {
            std::unique_lock lock(m_);
            cv_.wait(lock, [this] { return !free_.empty() || error_; });
            if (error_) std::rethrow_exception(error_);
            c = free_.back();
            free_.pop_back();
        }
        c->timing.t0_s = segment.t0_s;
        c->timing.rate_hz = segment.rate_hz;
        c->angles.assign(angles.begin(), angles.end());
        {
            std::lock_guard lock(m_);
            full_.push_back(c);
        }
        cv_.notify_all();
    }

    // Every row added is written (or the thread's error thrown); errno as the writes left it, for
    // the caller's "write failed" message (errno is the thread's own).
    void finish() {
        {
            std::lock_guard lock(m_);
            end_ = true;
        }
        cv_.notify_all();
        thread_.join();
        if (error_) std::rethrow_exception(error_);
        if (errno_ != 0) errno = errno_;
    }

private:
    struct Chunk {
        AlignedSegment timing;  // t0_s and rate_hz only: all the rows' times need
        std::vector<KneeAngleSample> angles;
    };

    void run() {
        errno = 0;
        try {
            std::string buf;
            while (true) {
                Chunk* c = nullptr;
                {
                    std::unique_lock lock(m_);
                    cv_.wait(lock, [this] { return stop_ || end_ || !full_.empty(); });
                    if (stop_ || full_.empty()) break;  // stopped, or every chunk written
                    c = full_.front();
                    full_.erase(full_.begin());
                }
                buf.clear();
                append_angles_csv_rows(buf, c->timing, c->angles);
                {
                    std::lock_guard lock(m_);
                    free_.push_back(c);
                }
                cv_.notify_all();
                out_ << buf;  // a failed write leaves the stream bad: the caller reports it
            }
        } catch (...) {
            std::lock_guard lock(m_);
            error_ = std::current_exception();
        }
        errno_ = errno;
        cv_.notify_all();
    }

    std::ostream& out_;  // written by the thread only, until finish()
    Chunk chunks_[4];
    std::mutex m_;
    std::condition_variable cv_;
    std::vector<Chunk*> free_, full_;  // full_ in row order
    bool stop_ = false, end_ = false;
    std::exception_ptr error_;
    int errno_ = 0;
    std::thread thread_;  // last: started when everything it uses exists
};

}  // namespace

void write_angles_csv_overlapped(const std::string& path, const std::function<bool(AnglesCsvRows& rows)>& produce) {
    detail::write_atomically(path, [&](std::ostream& out) {
        out << kAnglesCsvHeader;
        OverlappedRows rows(out);
        while (produce(rows)) {
        }
        rows.finish();
    });
}

AnglesCsv load_angles_csv(const std::string& path, const AnglesCsvColumns& want) {
    const auto in = open_input_stream(path, "an angles.csv file", kMaxPipedBytes);
    std::istream& f = *in;
    AnglesCsv a;
    a.path = path;
    std::string line;
    std::size_t lineno = 0;
    auto where = [&] { return fmt::format("{}:{}", path, lineno); };
    std::vector<std::string> names;
    while (std::getline(f, line)) {
        ++lineno;
        std::string_view l = detail::trim(line);
        if (lineno == 1 && l.starts_with("\xEF\xBB\xBF")) l.remove_prefix(3);
        if (l.empty()) continue;
        for (auto n : detail::split(l, ',')) names.emplace_back(detail::trim(n));
        break;
    }
    if (names.empty()) throw Error(path, "empty file (expected an angles.csv header)");
    auto col = [&](const char* n, bool required) -> int {
        const auto it = std::find(names.begin(), names.end(), n);
        if (it == names.end()) {
            if (required)
                throw Error(where(), fmt::format("missing column '{}' (angles.csv from 'kneeimu angle' expected)", n));
            return -1;
        }
        return static_cast<int>(it - names.begin());
    };
    const int c_time = col("time_s", true), c_flex = col("knee_flexion_deg", true),
              c_rate = want.shank_rate ? col("shank_rate_deg_s", true) : -1,
              c_gyr = want.estimates ? col("gyr_only_deg", false) : -1,
              c_acc = want.estimates ? col("acc_only_deg", false) : -1, c_flags = col("flags", false);
    a.has_gyr_only = c_gyr >= 0;
    a.has_acc_only = c_acc >= 0;
    a.has_flags = c_flags >= 0;
    constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
    while (std::getline(f, line)) {
        ++lineno;
        const std::string_view l = detail::trim(line);
        if (l.empty()) continue;
        const auto fields = detail::split(l, ',');
        if (fields.size() != names.size())
            throw Error(where(), fmt::format("{} fields, the header has {}", fields.size(), names.size()));
        auto number = [&](int c, bool may_be_empty) {
            const std::string_view s = detail::trim(fields[static_cast<std::size_t>(c)]);
            if (s.empty() && may_be_empty) return kNaN;
            double v = 0;
            const auto r = std::from_chars(s.data(), s.data() + s.size(), v);
            if (s.empty() || r.ec != std::errc() || r.ptr != s.data() + s.size())
                throw Error(where(), fmt::format("column '{}': '{}' is not a number", names[static_cast<std::size_t>(c)], s));
            if (!std::isfinite(v))
                throw Error(where(), fmt::format("column '{}': '{}' is not finite", names[static_cast<std::size_t>(c)], s));
            return v;
        };
        const double t = number(c_time, false);
        if (!a.time_s.empty() && !(t > a.time_s.back()))
            throw Error(where(), fmt::format("time_s {} does not increase (previous {})", t, a.time_s.back()));
        a.time_s.push_back(t);
        a.knee_flexion_deg.push_back(number(c_flex, false));
        if (want.estimates) {
            a.gyr_only_deg.push_back(c_gyr >= 0 ? number(c_gyr, false) : kNaN);
            a.acc_only_deg.push_back(c_acc >= 0 ? number(c_acc, true) : kNaN);
        }
        if (want.shank_rate) a.shank_rate_deg_s.push_back(number(c_rate, false));
        if (c_flags >= 0) {
            const double v = number(c_flags, false);
            if (v < 0 || v > 255 || v != std::floor(v))
                throw Error(where(), fmt::format("column 'flags': '{}' is not a flag byte", v));
            a.flags.push_back(static_cast<std::uint8_t>(v));
        } else {
            a.flags.push_back(0);
        }
    }
    if (a.size() < 2) throw Error(path, fmt::format("{} data rows; at least 2 needed", a.size()));
    return a;
}

}  // namespace kneeimu
