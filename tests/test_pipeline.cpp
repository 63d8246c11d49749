// The pipeline stage called directly (no program started): a simulated trial through the one
// trial run against the simulator's truth, the streamed run against the in-memory one, the
// manifest's errors with FILE:LINE, the summary's rows, and a small batch.
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

#include "kneeimu/error.hpp"
#include "kneeimu/pipeline.hpp"
#include "kneeimu/simulate.hpp"
#include "kneeimu/units.hpp"
#include "sim_pipeline.hpp"
#include "support/temp_dir.hpp"

namespace fs = std::filesystem;
using namespace kneeimu;
using kneeimu::test::slurp;
using kneeimu::test::write_file;

namespace {

class Pipeline : public kneeimu::test::TempDirTest {
protected:
    /// A calibration motion and a walk with the same random mounting, as files (PREFIX_thigh.txt ...).
    SimResult simulate_pair(double packet_loss = 0.01) {
        SimConfig c = kneeimu::test::sim_config(SimMotion::Calibration, 15.0, SimMounting::Random, 4, 1);
        c.packet_loss = packet_loss;
        write_simulation(simulate(c), p("cal"));
        SimConfig w = c;
        w.motion = SimMotion::Walking;
        w.duration_s = 12.0;
        w.noise_seed = 2;
        const SimResult walk = simulate(w);
        write_simulation(walk, p("walk"));
        return walk;
    }
    TrialInput input(const std::string& prefix) const {
        TrialInput in;
        in.thigh_path = p(prefix + "_thigh.txt");
        in.shank_path = p(prefix + "_shank.txt");
        return in;
    }
};

// RMSE of the fused angle against the truth after `from_s`, matched by time [deg].
double rmse_deg(const AngleResult& r, const SimTruth& truth, double from_s) {
    double se = 0;
    std::size_t n = 0;
    for (const auto& t : r.tracks)
        for (std::size_t k = 0; k < t.angles.size(); ++k) {
            const double time = t.segment->time_s(k);
            const auto i = static_cast<std::size_t>(std::llround(time * t.segment->rate_hz));
            if (time < from_s || i >= truth.knee_flexion_rad.size()) continue;
            const double e = (t.angles[k].fused_rad - truth.knee_flexion_rad[i]) * kDegPerRad;
            se += e * e;
            ++n;
        }
    return n ? std::sqrt(se / static_cast<double>(n)) : NAN;
}

TEST_F(Pipeline, SimulatedTrialEqualsTheTruth) {
    const SimResult walk = simulate_pair();
    CalibrateParams cp;
    cp.input = input("cal");
    cp.calibration_path = p("calibration.json");
    const Calibration cal = run_calibrate(cp);
    EXPECT_TRUE(fs::exists(cp.calibration_path));
    // The tolerances of test_batch (axes) and test_angle/test_cli (angle RMSE after 3 s).
    EXPECT_LT(kneeimu::test::axis_error_deg(cal.j_thigh, walk.truth.j_thigh), 5.0);
    EXPECT_LT(kneeimu::test::axis_error_deg(cal.j_shank, walk.truth.j_shank), 5.0);

    AngleParams ap;
    ap.input = input("walk");
    ap.calibration_path = cp.calibration_path;
    ap.angles_path = p("angles.csv");
    ap.keep = true;
    const AngleResult r = run_angle(ap);
    EXPECT_LT(rmse_deg(r, walk.truth, 3.0), 1.0);
    EXPECT_TRUE(r.notices.empty());
    // Lost packets are bridged: every truth sample has an angle, and they are counted.
    EXPECT_EQ(r.stats.samples, walk.truth.time_s.size());
    EXPECT_EQ(r.stats.segments, 1u);
    EXPECT_GT(r.stats.lost_packets, 0u);
    EXPECT_NEAR(r.stats.duration_s, walk.truth.time_s.back(), 1e-9);
    EXPECT_DOUBLE_EQ(r.stats.rate_hz, 100.0);
    const std::string csv = slurp(ap.angles_path);
    EXPECT_EQ(static_cast<std::size_t>(std::count(csv.begin(), csv.end(), '\n')), r.stats.samples + 1);

    GaitRunParams gp;
    gp.angles_path = ap.angles_path;
    gp.gait_json_path = p("gait.json");
    const GaitRunResult g = run_gait(gp);
    EXPECT_EQ(g.strides_path, p("gait_strides.csv"));
    EXPECT_TRUE(fs::exists(g.strides_path));
    const double stride_s = SimConfig{}.stride_time_s;
    EXPECT_NEAR(g.left.cadence_steps_per_min, 120.0 / stride_s, 0.01 * 120.0 / stride_s);
    EXPECT_NEAR(static_cast<double>(g.left.strides.size()), static_cast<double>(walk.truth.heel_strike_s.size()) - 1,
                2.0);
}

// The streamed run (AlignStream in small chunks) gives exactly the angles of the whole recording
// in memory, so bounded memory changes no number.
TEST_F(Pipeline, StreamedRunEqualsInMemory) {
    SimConfig c = kneeimu::test::sim_config(SimMotion::Walking, 8.0, SimMounting::Random, 5, 3);
    c.packet_loss = 0.02;
    const SimResult sim = simulate(c);
    const Calibration cal = calibrate(kneeimu::test::aligned(sim));
    const auto segs = align(sim.thigh, sim.shank);
    const auto whole = estimate_angles(segs.front(), cal);

    RecordingRows t(sim.thigh), s(sim.shank);
    AlignStream stream(t, s, {}, 97);
    TrialAngles run([&](std::vector<AlignedChunk>& ch) { return stream.next(ch); }, cal, stream.rate_hz(), {});
    std::vector<KneeAngleSample> streamed;
    std::size_t chunks = 0;
    while (run.next([&](const AlignedChunk&, const std::vector<KneeAngleSample>& a) {
        streamed.insert(streamed.end(), a.begin(), a.end());
        ++chunks;
    })) {
    }
    EXPECT_GT(chunks, 5u);
    ASSERT_EQ(streamed.size(), whole.size());
    for (std::size_t k = 0; k < whole.size(); ++k) ASSERT_EQ(streamed[k].fused_rad, whole[k].fused_rad) << k;

    // Segments in memory through the same run: the same stats as the stream's.
    TrialAngles mem(chunks_of(segs), cal, segs.front().rate_hz, {});
    while (mem.next({})) {
    }
    EXPECT_EQ(mem.stats().samples, run.stats().samples);
    EXPECT_EQ(mem.stats().lost_packets, run.stats().lost_packets);
    EXPECT_EQ(mem.stats().acc_undefined_samples, run.stats().acc_undefined_samples);
    EXPECT_DOUBLE_EQ(mem.stats().duration_s, run.stats().duration_s);
}

TEST_F(Pipeline, OutputNamingAnInputIsRefused) {
    simulate_pair(0.0);
    TrialInput in = input("walk");
    try {
        resolve_inputs(in, {in.shank_path});
        FAIL() << "no error";
    } catch (const Error& e) {
        EXPECT_EQ(e.where(), in.shank_path);
        EXPECT_NE(e.reason().find("would overwrite the input file"), std::string::npos) << e.what();
    }
    in.shank_path.clear();
    EXPECT_THROW(resolve_inputs(in), Error);  // --shank missing
}

TEST(Manifest, ErrorsNameFileAndLine) {
    auto error_of = [](const std::string& text) {
        try {
            parse_manifest(text, "study.csv");
        } catch (const Error& e) {
            return std::string(e.what());
        }
        return std::string("no error");
    };
    EXPECT_EQ(error_of("# study\npatient,visit,thigh\nP1,V1,a.txt\n").rfind("study.csv:2: the header has no column 'shank'", 0),
              0u);
    EXPECT_EQ(error_of("patient,visit,thigh,shank\nP1,V1,a.txt,b.txt\nP2,\"V1,b.txt\n"),
              "study.csv:3: unterminated quoted field");
    EXPECT_EQ(error_of("patient,visit,thigh,shank\nP1,\"V1\" x,a.txt,b.txt\n"), "study.csv:2: text after a closing quote");
    EXPECT_EQ(error_of("patient,visit,thigh,shank\n\n"), "study.csv: the manifest has a header but no trials");

    // Problems of one row fail that row only, with its line; quoted fields may span lines.
    const Manifest m = parse_manifest("patient;visit;thigh;shank;calibration;calibration_thigh;calibration_shank;notes\n"
                                      "P1;V1;d/a.txt;d/b.txt;c.json;ct.txt;cs.txt;\"two\nlines\"\n"
                                      "P1;V1;a.txt;b.txt;;;;\n"
                                      "\"P 2\";V1;;b.txt;;;;\n",
                                      "dir/study.csv");
    ASSERT_EQ(m.trials.size(), 3u);
    EXPECT_EQ(m.ignored_columns, std::vector<std::string>{"notes"});
    EXPECT_EQ(m.trials[0].where, "dir/study.csv:2");
    EXPECT_NE(m.trials[0].error.find("not both"), std::string::npos);
    EXPECT_EQ(m.trials[0].thigh_path, "dir/d/a.txt");
    EXPECT_EQ(m.trials[1].where, "dir/study.csv:4");
    EXPECT_NE(m.trials[1].error.find("as row 1"), std::string::npos);
    EXPECT_FALSE(m.trials[1].owns_folder);
    EXPECT_EQ(m.trials[2].name, "P_2_V1");
    EXPECT_EQ(m.trials[2].error, "no thigh file");
}

TEST(Summary, RowsInColumnOrder) {
    const auto& cols = summary_columns();
    ASSERT_EQ(cols.size(), 46u);
    EXPECT_EQ(cols.front(), "row");
    EXPECT_EQ(cols[3], "side");
    EXPECT_EQ(cols[5], "status");
    EXPECT_EQ(cols[7], "notes");
    EXPECT_EQ(cols.back(), "sit_to_stand_count");
    SummaryRow a{{"row", "1"}, {"trial", "P1_V1"}, {"status", "failed"}, {"error", "x.txt:3: bad, \"very\""}};
    const std::string csv = summary_csv({a, {{"row", "2"}, {"status", "ok"}, {"stride_count", "7"}}});
    const auto l1 = csv.find('\n'), l2 = csv.find('\n', l1 + 1);
    EXPECT_EQ(csv.substr(0, 33), "row,patient,visit,side,trial,stat");
    EXPECT_EQ(csv.substr(l1 + 1, l2 - l1 - 1),
              "1,,,,P1_V1,failed,\"x.txt:3: bad, \"\"very\"\"\"" + std::string(cols.size() - 7, ','));
    const std::string row2 = csv.substr(l2 + 1);
    EXPECT_EQ(std::count(row2.begin(), row2.end(), ','), static_cast<long>(cols.size() - 1));
    EXPECT_EQ(row2.rfind("2,,,,,ok,", 0), 0u);
}

TEST_F(Pipeline, BatchRowsAreEachTrialsResults) {
    simulate_pair(0.0);
    CalibrateParams cp;
    cp.input = input("cal");
    cp.calibration_path = p("c.json");
    run_calibrate(cp);
    write_file(p("study.csv"), "patient,visit,thigh,shank,calibration\n"
                               "P1,V1,walk_thigh.txt,walk_shank.txt,c.json\n"
                               "P2,V1,missing_thigh.txt,walk_shank.txt,\n");
    const Manifest m = read_manifest(p("study.csv"));
    BatchParams bp;
    bp.outdir = p("out");
    bp.jobs = 1;
    prepare_batch_outdir(m, bp.outdir);
    std::vector<std::string> lines;
    const BatchResult r = run_batch(m, bp, [&](const BatchTrialDone& d) { lines.push_back(batch_trial_line(d)); });
    ASSERT_EQ(r.rows.size(), 2u);
    EXPECT_EQ(r.failed, 1u);
    EXPECT_EQ(r.summary_path, p("out/summary.csv"));
    ASSERT_EQ(lines.size(), 2u);
    EXPECT_EQ(lines[1].rfind("P2_V1 (row 2) failed: ", 0), 0u) << lines[1];
    const SummaryRow& ok = r.rows[0];
    ASSERT_EQ(ok.at("status"), "ok") << ok.at("error");
    EXPECT_EQ(ok.at("calibration_from"), "file");
    // The row holds what `gait` makes of the trial's angles.csv, and the streamed run's counts.
    GaitRunParams gp;
    gp.angles_path = p("out/P1_V1/angles.csv");
    gp.gait_json_path = p("g.json");
    const GaitRunResult g = run_gait(gp);
    EXPECT_EQ(ok.at("stride_count"), std::to_string(g.left.strides.size()));
    EXPECT_DOUBLE_EQ(std::stod(ok.at("cadence_steps_per_min")), g.left.cadence_steps_per_min);
    const std::string angles = slurp(gp.angles_path);
    EXPECT_EQ(ok.at("samples"), std::to_string(std::count(angles.begin(), angles.end(), '\n') - 1));
    EXPECT_EQ(ok.at("segments"), "1");
    EXPECT_NE(r.rows[1].at("error").find("missing_thigh.txt"), std::string::npos);
    EXPECT_EQ(slurp(r.summary_path), summary_csv(r.rows));

    // A stop asked before the start: nothing runs, nothing is summarised as done.
    std::atomic<int> stop{2};
    bp.outdir = p("out2");
    bp.stop = &stop;
    prepare_batch_outdir(m, bp.outdir);
    const BatchResult s = run_batch(m, bp);
    EXPECT_EQ(s.stopped_by, 2);
    EXPECT_EQ(s.finished, 0u);
    EXPECT_TRUE(s.rows.empty());
    EXPECT_FALSE(fs::exists(p("out2/P1_V1/angles.csv")));
}

}  // namespace

// Issue 15.5: a trial without walking says so and what it found, never "cadence nan".
TEST(GaitText, NoWalkingSaysSoAndWhatWasFoundInstead) {
    GaitSide still;
    still.cadence_steps_per_min = std::nan("");
    still.stride_time_s.mean = std::nan("");
    std::string t = gait_side_text(still, "");
    EXPECT_EQ(t.find("nan"), std::string::npos) << t;
    EXPECT_NE(t.find("no walking bout found (0 swing peak(s)"), std::string::npos) << t;
    EXPECT_NE(t.find("--min-swing-peak"), std::string::npos) << t;
    EXPECT_NE(t.find("a still or non-walking trial"), std::string::npos) << t;

    GaitSide chair = still;
    chair.events.push_back({GaitEventType::MidSwing, 3.0, 300, 2.0, 0});
    chair.sit_to_stand.repetitions.resize(5);
    chair.sit_to_stand.five_times_sit_to_stand_s = 12.34;
    t = gait_side_text(chair, "left: ");
    EXPECT_EQ(t.find("nan"), std::string::npos) << t;
    EXPECT_EQ(t.rfind("left: no walking bout found (1 swing peak(s)", 0), 0u) << t;
    EXPECT_NE(t.find("found instead: 5 sit-to-stand repetition(s), five-times sit-to-stand 12.3 s"), std::string::npos) << t;

    // With strides: the usual summary line.
    GaitSide walk = still;
    walk.strides.resize(3);
    walk.level_stride_count = 3;
    EXPECT_NE(gait_side_text(walk, "").find("3 strides in"), std::string::npos);
}

namespace {

TEST(PartialOverlapNotice, OnlyEndsOfHalfASecondOrMoreAreSaid) {
    kneeimu::AlignTrim t;
    t.rate_hz = 100.0;
    t.thigh_start_packets = 1;  // real pairs start 0-1 packets apart: no note
    EXPECT_FALSE(kneeimu::pairing_notice(t, "t.txt", "s.txt"));
    t.shank_end_packets = 50;  // 0.5 s: said, and only it
    const auto n = kneeimu::pairing_notice(t, "t.txt", "s.txt");
    ASSERT_TRUE(n);
    EXPECT_NE(n->text.find("the last 0.50 s (50 packets) of s.txt"), std::string::npos) << n->text;
    EXPECT_EQ(n->text.find("t.txt (before"), std::string::npos) << n->text;
}

}  // namespace
