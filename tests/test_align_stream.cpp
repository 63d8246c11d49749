// AlignStream (the align stage in bounded-memory chunks) against align() on the whole recordings:
// random losses, bad values, long gaps, different starts and counter wraps, many chunk sizes.
#include <cmath>
#include <limits>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "kneeimu/align.hpp"
#include "kneeimu/error.hpp"
#include "kneeimu/recording.hpp"
#include "kneeimu/units.hpp"

using namespace kneeimu;

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// A recording of counters [first, first + n) with random lost runs and bad values.
ImuRecording random_recording(std::mt19937& rng, const std::string& name, std::int64_t first, std::int64_t n,
                              double loss, double bad, int max_run) {
    std::uniform_real_distribution<double> u(0.0, 1.0);
    std::uniform_int_distribution<int> run(1, max_run);
    std::normal_distribution<double> g(0.0, 1.0);
    ImuRecording r;
    r.source = name;
    r.rate_hz = 100.0;
    std::size_t line = 5;
    for (std::int64_t c = first; c < first + n; ++c, ++line) {
        if (u(rng) < loss) {  // a lost run
            const int len = run(rng);
            c += len - 1;
            line += static_cast<std::size_t>(len - 1);
            continue;
        }
        Eigen::Vector3d a(g(rng), g(rng), kNominalGravity_m_s2 + g(rng)), w(g(rng), g(rng), g(rng));
        if (u(rng) < bad) a[static_cast<int>(u(rng) * 3)] = kNaN;
        if (u(rng) < bad) w[static_cast<int>(u(rng) * 3)] = std::numeric_limits<double>::infinity();
        r.counter.push_back(c);
        r.acc_m_s2.push_back(a);
        r.gyr_rad_s.push_back(w);
        r.line.push_back(line);
    }
    return r;
}

struct Outcome {
    std::optional<std::string> error;
    std::vector<AlignedSegment> segments;
};

Outcome batch(const ImuRecording& t, const ImuRecording& s, const AlignOptions& o) {
    Outcome out;
    try {
        out.segments = align(t, s, o);
    } catch (const Error& e) {
        out.error = e.what();
    }
    return out;
}

// The chunks joined where they continue: what align() returns for the whole recording.
Outcome streamed(const ImuRecording& t, const ImuRecording& s, const AlignOptions& o, std::size_t chunk,
                 std::size_t& chunks_seen) {
    Outcome out;
    try {
        RecordingRows rt(t), rs(s);
        AlignStream stream(rt, rs, o, chunk);
        std::vector<AlignedChunk> part;
        while (stream.next(part)) {
            ++chunks_seen;
            for (auto& ch : part) {
                if (!ch.continues) {
                    out.segments.push_back(std::move(ch.segment));
                    continue;
                }
                EXPECT_FALSE(out.segments.empty());
                auto& a = out.segments.back();
                const auto& b = ch.segment;
                EXPECT_EQ(b.first_counter, a.first_counter + static_cast<std::int64_t>(a.size()));
                EXPECT_NEAR(b.t0_s, a.time_s(a.size()), 1e-9);
                append_segment(a, b);
            }
        }
    } catch (const Error& e) {
        out.error = e.what();
    }
    return out;
}

void expect_same(const Outcome& want, const Outcome& got, const std::string& what) {
    ASSERT_EQ(want.error.has_value(), got.error.has_value())
        << what << ": batch " << want.error.value_or("ok") << " / stream " << got.error.value_or("ok");
    if (want.error) {
        EXPECT_EQ(*want.error, *got.error) << what;
        return;
    }
    ASSERT_EQ(want.segments.size(), got.segments.size()) << what;
    for (std::size_t i = 0; i < want.segments.size(); ++i) {
        const auto& a = want.segments[i];
        const auto& b = got.segments[i];
        ASSERT_EQ(a.size(), b.size()) << what << " segment " << i;
        EXPECT_EQ(a.first_counter, b.first_counter) << what;
        EXPECT_NEAR(a.t0_s, b.t0_s, 1e-9) << what;
        EXPECT_EQ(a.rate_hz, b.rate_hz);
        EXPECT_EQ(a.flags, b.flags) << what << " segment " << i;
        for (std::size_t k = 0; k < a.size(); ++k) {
            // Interpolated values are computed over the same two ends: equal, not just close.
            ASSERT_EQ(a.thigh_acc_m_s2[k], b.thigh_acc_m_s2[k]) << what << " sample " << k;
            ASSERT_EQ(a.thigh_gyr_rad_s[k], b.thigh_gyr_rad_s[k]) << what << " sample " << k;
            ASSERT_EQ(a.shank_acc_m_s2[k], b.shank_acc_m_s2[k]) << what << " sample " << k;
            ASSERT_EQ(a.shank_gyr_rad_s[k], b.shank_gyr_rad_s[k]) << what << " sample " << k;
        }
    }
}

}  // namespace

TEST(AlignStream, EqualsBatchAlignOnRandomRecordings) {
    std::mt19937 rng(12345);
    int errors = 0, splits = 0, multi_chunk = 0;
    for (int trial = 0; trial < 120; ++trial) {
        std::uniform_int_distribution<int> off(-300, 300), len(200, 3000);
        const double loss = (trial % 4 == 0) ? 0.0 : 0.004 * (trial % 5);
        const double bad = (trial % 3 == 0) ? 0.0 : 0.003 * (trial % 4);
        const int max_run = trial % 7 == 0 ? 60 : 12;  // sometimes longer than max_gap_s
        // The shank's counters on the other side of a wrap in every third trial.
        const std::int64_t wrap = (trial % 3 == 1) ? 65536 : (trial % 3 == 2 ? -65536 : 0);
        const ImuRecording t = random_recording(rng, "thigh.txt", 1000 + off(rng), len(rng), loss, bad, max_run);
        const ImuRecording s = random_recording(rng, "shank.txt", 1000 + off(rng) - wrap, len(rng), loss, bad, max_run);
        for (bool split : {false, true}) {
            AlignOptions o;
            o.split = split;
            const Outcome want = batch(t, s, o);
            errors += want.error ? 1 : 0;
            splits += (!want.error && want.segments.size() > 1) ? 1 : 0;
            for (std::size_t chunk : {16u, 53u, 400u, 100000u}) {
                std::size_t chunks = 0;
                const Outcome got = streamed(t, s, o, chunk, chunks);
                multi_chunk += chunks > 1 ? 1 : 0;
                expect_same(want, got, "trial " + std::to_string(trial) + (split ? " split" : "") + " chunk " +
                                           std::to_string(chunk));
            }
        }
    }
    // The cases this is about did occur.
    EXPECT_GT(errors, 5);
    EXPECT_GT(splits, 5);
    EXPECT_GT(multi_chunk, 300);
}

TEST(AlignStream, NoCommonPacketsAndEmptySourceSayWhatAlignSays) {
    std::mt19937 rng(7);
    const ImuRecording t = random_recording(rng, "thigh.txt", 100, 500, 0.0, 0.0, 1);
    const ImuRecording s = random_recording(rng, "shank.txt", 5000, 500, 0.0, 0.0, 1);
    std::size_t chunks = 0;
    expect_same(batch(t, s, {}), streamed(t, s, {}, 64, chunks), "disjoint");
    expect_same(batch(s, t, {}), streamed(s, t, {}, 64, chunks), "disjoint, reversed");
    ImuRecording empty;
    empty.source = "empty.txt";
    empty.rate_hz = 100.0;
    expect_same(batch(t, empty, {}), streamed(t, empty, {}, 64, chunks), "empty shank");
    ImuRecording other_rate = s;
    other_rate.rate_hz = 120.0;
    expect_same(batch(t, other_rate, {}), streamed(t, other_rate, {}, 64, chunks), "rates");
}
