// Issue 12: calibrations the data cannot support are refused with their reason; a trial whose
// sensors are not the calibration's is refused; one sensor given twice is an error. Each case
// below was accepted as "good" (or silently used) before these checks.
#include <gtest/gtest.h>

#include <fstream>
#include <iterator>
#include <string>

#include "kneeimu/align.hpp"
#include "kneeimu/angle.hpp"
#include "kneeimu/calibration.hpp"
#include "kneeimu/error.hpp"
#include "kneeimu/gait.hpp"
#include "sim_pipeline.hpp"
#include "support/temp_dir.hpp"

using namespace kneeimu;
using namespace kneeimu::test;

namespace {

using kneeimu::test::swapped;

// The refusal message of calibrate(seg, opt), or "" when it is accepted.
std::string refusal(const AlignedSegment& seg, CalibrationOptions opt = {}) {
    try {
        (void)calibrate(seg, opt, {"t.txt", "s.txt"});
        return "";
    } catch (const Error& e) {
        return e.what();
    }
}

bool contains(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

const SimMounting kMounts[] = {SimMounting::Upright, SimMounting::UpsideDown, SimMounting::Random};

TEST(CalibrationChecks, SwappedThighAndShankAreRefusedSayingSo) {
    for (std::uint64_t seed = 1; seed <= 3; ++seed) {
        for (SimMotion m : {SimMotion::Calibration, SimMotion::Walking}) {
            const auto seg = aligned(simulate(sim_config(m, 20.0, kMounts[seed - 1], seed, seed + 7)));
            EXPECT_EQ(refusal(seg), "") << seed;
            const std::string r = refusal(swapped(seg));
            EXPECT_TRUE(contains(r, "thigh and shank appear swapped")) << seed << ": " << r;
        }
    }
}

TEST(CalibrationChecks, ZeroPeriodInsideTheWalkIsRefused) {
    // `--zero 12:14` in the middle of walking was accepted as good; standing then read -21 deg.
    for (std::uint64_t seed = 1; seed <= 3; ++seed) {
        const auto seg = aligned(simulate(sim_config(SimMotion::Walking, 30.0, kMounts[seed - 1], seed, seed)));
        CalibrationOptions o;
        o.zero_s = std::make_pair(12.0, 14.0);
        const std::string r = refusal(seg, o);
        EXPECT_TRUE(contains(r, "is not still")) << r;
        o.force = true;
        const Calibration c = calibrate(seg, o);
        EXPECT_EQ(c.quality.verdict, CalibrationVerdict::Poor);
    }
}

TEST(CalibrationChecks, ZeroPoseNotStraightIsRefusedNotSignFlipped) {
    // A trial that starts bent (or sitting) took that pose as 0 deg; the knee then read far
    // "beyond straight" during the walk and the sign rule could flip flexion negative.
    for (std::uint64_t seed = 1; seed <= 3; ++seed) {
        SimConfig c = sim_config(SimMotion::Walking, 30.0, kMounts[seed - 1], seed, seed);
        c.start_flexion_deg = 50.0;
        const auto seg = aligned(simulate(c));
        const std::string r = refusal(seg);
        EXPECT_TRUE(contains(r, "does not look like a straight leg")) << seed << ": " << r;
    }
}

TEST(CalibrationChecks, SensorsFromTwoRecordingsDoNotFitTheHingeModel) {
    // Thigh of one walk with the shank of another (other mounting, other noise): nothing ties
    // the two gyroscopes, and the hinge model explains little of the motion.
    const SimResult a = simulate(sim_config(SimMotion::Calibration, 20.0, SimMounting::Random, 3, 3));
    SimConfig cb = sim_config(SimMotion::Walking, 20.0, SimMounting::Random, 4, 4);
    const SimResult b = simulate(cb);
    AlignedSegment seg = aligned(a);
    const AlignedSegment other = aligned(b);
    const std::size_t n = std::min(seg.size(), other.size());
    seg.shank_acc_m_s2.assign(other.shank_acc_m_s2.begin(), other.shank_acc_m_s2.begin() + static_cast<long>(n));
    seg.shank_gyr_rad_s.assign(other.shank_gyr_rad_s.begin(), other.shank_gyr_rad_s.begin() + static_cast<long>(n));
    seg.thigh_acc_m_s2.resize(n);
    seg.thigh_gyr_rad_s.resize(n);
    seg.flags.resize(n);
    const std::string r = refusal(seg);
    EXPECT_FALSE(r.empty());
    EXPECT_TRUE(contains(r, "does not fit this motion") || contains(r, "two halves")) << r;
}

TEST(CalibrationChecks, GoodCalibrationsOverMountingsAndMotionsPass) {
    for (std::uint64_t seed = 1; seed <= 6; ++seed) {
        for (SimMotion m : {SimMotion::Calibration, SimMotion::Walking}) {
            const auto seg = aligned(simulate(sim_config(m, 20.0, kMounts[seed % 3], seed, seed + 30)));
            const Calibration c = calibrate(seg);
            EXPECT_EQ(c.quality.verdict, CalibrationVerdict::Good) << seed;
            EXPECT_LT(c.quality.residual_ratio, 0.2);
            EXPECT_GT(c.quality.thigh_sensor_above_knee, 0.5);
            EXPECT_GT(c.quality.shank_sensor_below_knee, 0.5);
            EXPECT_GT(c.quality.flexion_p02_deg, -5.0);
        }
    }
}

TEST(Provenance, CalibrationRecordsEachSensorAndRefusesOtherDevices) {
    const SimResult sim = simulate(sim_config(SimMotion::Calibration, 20.0, SimMounting::Random, 3, 3));
    const Calibration c = calibrate(aligned(sim));
    EXPECT_EQ(c.thigh_sensor.device_id, sim.thigh.device_id);
    EXPECT_EQ(c.shank_sensor.device_id, sim.shank.device_id);
    EXPECT_DOUBLE_EQ(c.shank_sensor.rate_hz, 100.0);
    const SensorSource t{"trial_thigh.txt", sim.thigh.device_id, 100.0};
    const SensorSource s{"trial_shank.txt", sim.shank.device_id, 100.0};
    EXPECT_TRUE(calibration_mismatch(c, t, s).empty());
    // Another shank sensor: named, both ids.
    const SensorSource other{"other.txt", "00B40BA5", 100.0};
    const auto p = calibration_mismatch(c, t, other);
    ASSERT_EQ(p.size(), 1u);
    EXPECT_TRUE(contains(p[0], "00B40BA5") && contains(p[0], sim.shank.device_id)) << p[0];
    EXPECT_THROW(check_calibration_matches(c, t, other, "cal.json", false), Error);
    EXPECT_NO_THROW(check_calibration_matches(c, t, other, "cal.json", true));
    // Exchanged: said so.
    const auto x = calibration_mismatch(c, s, t);
    ASSERT_EQ(x.size(), 1u);
    EXPECT_TRUE(contains(x[0], "exchanged")) << x[0];
    // Unknown ids (a file without one) cannot be compared: no refusal.
    EXPECT_TRUE(calibration_mismatch(c, {"a.csv", "", 100.0}, {"b.csv", "", 100.0}).empty());
}

TEST(Provenance, SavedAndLoaded) {
    const SimResult sim = simulate(sim_config(SimMotion::Calibration, 20.0, SimMounting::Random, 3, 3));
    const Calibration c = calibrate(aligned(sim));
    const TempDir tmp("prov");
    const std::string path = tmp.p("prov_cal.json");
    save_calibration(path, c);
    const Calibration l = load_calibration(path);
    EXPECT_EQ(l.thigh_sensor.device_id, c.thigh_sensor.device_id);
    EXPECT_EQ(l.shank_sensor.file, c.shank_sensor.file);
    EXPECT_DOUBLE_EQ(l.shank_sensor.rate_hz, c.shank_sensor.rate_hz);
    EXPECT_DOUBLE_EQ(l.quality.split_axis_deg, c.quality.split_axis_deg);
}

TEST(TwoSensors, TheSameSensorTwiceIsAnError) {
    const SimResult sim = simulate(sim_config(SimMotion::Calibration, 5.0, SimMounting::Random, 3, 3));
    // Same device id.
    ImuRecording other = sim.shank;
    other.device_id = sim.thigh.device_id;
    try {
        (void)align(sim.thigh, other);
        FAIL();
    } catch (const Error& e) {
        EXPECT_TRUE(contains(e.what(), "the same sensor")) << e.what();
    }
    // Same file, no ids.
    ImuRecording a = sim.thigh, b = sim.shank;
    a.device_id.clear();
    b.device_id.clear();
    a.source = b.source = "walk.csv";
    EXPECT_THROW((void)align(a, b), Error);
    // Identical samples under other names.
    ImuRecording c = sim.thigh;
    c.source = "copy.txt";
    c.device_id = "00B4COPY";
    try {
        (void)align(sim.thigh, c);
        FAIL();
    } catch (const Error& e) {
        EXPECT_TRUE(contains(e.what(), "identical samples")) << e.what();
    }
}

}  // namespace

namespace {

// Issue 18.13: absurd calibration files are refused at load, naming the field.
TEST(CalibrationFile, AbsurdValuesAreRefusedNamingTheField) {
    const SimResult sim = simulate(sim_config(SimMotion::Calibration, 20.0, SimMounting::Random, 3, 3));
    const TempDir tmp("absurd");
    const std::string good = tmp.p("absurd_good.json");
    save_calibration(good, calibrate(aligned(sim)));
    const std::string text = slurp(good);
    struct Case {
        const char* from;
        const char* to;
        const char* says;
    };
    auto replaced = [&](const std::string& from, const std::string& to) {
        std::string t = text;
        const auto k = t.find(from);
        EXPECT_NE(k, std::string::npos) << from;
        if (k != std::string::npos) t.replace(k, from.size(), to);
        return t;
    };
    const Case cases[] = {
        {"\"version\": 1", "\"version\": 99", "version 99"},
        {"\"version\": 1,", "", "'version' missing"},
        {"\"zero_offset_deg\":", "\"zero_offset_deg\": 1e308, \"x\":", "zero_offset_deg"},
        {"\"rate_hz\": 100.0,\n  \"shank_sensor\"", "\"rate_hz\": 1e9,\n  \"shank_sensor\"", "rate_hz"},
        {"\"verdict\": \"good\"", "\"verdict\": 5", "quality.verdict"},
        {"\"format\":", "\"j_thigh\": [1, 0, 0], \"format\":", "appears twice"},
    };
    for (const auto& c : cases) {
        const std::string p = tmp.p("absurd.json");
        write_file(p, replaced(c.from, c.to));
        try {
            (void)load_calibration(p);
            ADD_FAILURE() << "accepted: " << c.to;
        } catch (const Error& e) {
            EXPECT_TRUE(contains(e.what(), c.says)) << e.what();
        }
    }
    // A joint centre 1e308 m away.
    Calibration far = load_calibration(good);
    far.o_thigh_m = Eigen::Vector3d(1e308, 0, 0);
    save_calibration(good, far);
    EXPECT_THROW((void)load_calibration(good), Error);
}

}  // namespace

namespace {

// Issue 12.2: a trial that starts seated took sitting as 0 deg; the range rule then made flexion
// negative (sitting read -80 deg on a real recording). Now refused, saying why; with a separate
// calibration recording the seated periods read positive.
TEST(CalibrationChecks, SeatedZeroIsRefusedAndSittingReadsPositiveWithAStandingCalibration) {
    for (std::uint64_t seed = 1; seed <= 3; ++seed) {
        const SimResult sts = simulate(sim_config(SimMotion::SitToStand, 30.0, kMounts[seed - 1], seed, seed));
        const std::string r = refusal(aligned(sts));
        EXPECT_TRUE(contains(r, "not upright in the zero period")) << seed << ": " << r;
        const Calibration cal =
            calibrate(aligned(simulate(sim_config(SimMotion::Calibration, 20.0, kMounts[seed - 1], seed, seed + 9))));
        const AlignedSegment seg = aligned(sts);
        const auto angles = estimate_angles(seg, cal);
        // Seated at the start (first second): the truth is well flexed, and so is the estimate.
        ASSERT_GT(sts.truth.knee_flexion_rad[50] * kDegPerRad, 60.0);
        EXPECT_GT(angles[50].fused_rad * kDegPerRad, 60.0) << seed;
    }
}

}  // namespace

#include <sys/stat.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>

namespace {

// Issue 18.8: a calibration.json, angles.csv or gait.json that is a FIFO with no writer is an
// error within seconds, not a hang (read once through read_input_file).
TEST(FifoInputs, CalibrationAnglesAndGaitFifosWithoutAWriterAreErrors) {
    const TempDir tmp("fifo_inputs");
    const std::string fifo = tmp.p("in.fifo");
    ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
    const auto t0 = std::chrono::steady_clock::now();
    EXPECT_THROW((void)load_calibration(fifo), Error);
    EXPECT_THROW((void)load_gait_inputs(fifo), Error);
    EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(30));
}

}  // namespace

// Issue 15.8: a recording too short for a calibration says so, with what is needed.
TEST(CalibrationChecks, TooShortARecordingSaysSoWithWhatIsNeeded) {
    const AlignedSegment seg = aligned(simulate(sim_config(SimMotion::Calibration, 0.35, SimMounting::Upright, 1, 1)));
    try {
        (void)calibrate(seg, {}, {"short_thigh.txt", "short_shank.txt"});
        FAIL() << "a 0.35 s recording was calibrated";
    } catch (const Error& e) {
        EXPECT_EQ(std::string(e.what()),
                  "short_thigh.txt: calibration recording too short: 0.35 s; at least 4.0 s needed (1.0 s standing "
                  "still with the leg straight, then 3.0 s of leg motion)");
    }
    // With the zero named (--zero), only the motion is needed.
    CalibrationOptions opt;
    opt.zero_s = std::pair{0.0, 0.2};
    try {
        (void)calibrate(seg, opt, {"short_thigh.txt"});
        FAIL();
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("at least 3.0 s needed (3.0 s of leg motion)"), std::string::npos) << e.what();
    }
}
