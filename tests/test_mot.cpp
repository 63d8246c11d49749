// OpenSim .mot output: layout of OpenSim's IK output, degrees, knee flexion negative.
#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "kneeimu/mot.hpp"
#include "kneeimu/pipeline.hpp"
#include "kneeimu/units.hpp"
#include "shared_data.hpp"
#include "support/temp_dir.hpp"

using namespace kneeimu;

namespace {
struct Mot {
    std::vector<std::string> header;
    std::vector<std::string> columns;
    std::vector<std::vector<double>> rows;
};
Mot parse_mot(const std::string& path) {
    std::ifstream f(path);
    Mot m;
    std::string line;
    while (std::getline(f, line) && line != "endheader") m.header.push_back(line);
    std::getline(f, line);
    std::istringstream h(line);
    for (std::string c; std::getline(h, c, '\t');) m.columns.push_back(c);
    while (std::getline(f, line)) {
        std::istringstream r(line);
        std::vector<double> v;
        for (double x; r >> x;) v.push_back(x);
        m.rows.push_back(v);
    }
    return m;
}
bool has(const std::vector<std::string>& h, const std::string& s) {
    return std::find(h.begin(), h.end(), s) != h.end();
}
}  // namespace

TEST(Mot, ReferenceFileHasFlexionNegative) {
    KNEEIMU_REQUIRE_SHARED("data/opensim/subject01_walk_IK.mot");
    const Mot ref = parse_mot(test::shared_path("data/opensim/subject01_walk_IK.mot"));
    EXPECT_TRUE(has(ref.header, "version=1"));
    EXPECT_TRUE(has(ref.header, "inDegrees=yes"));
    ASSERT_EQ(ref.columns.at(0), "time");
    // The stored excerpt (first rows of the walk, loading response) has the knee flexing from ~5 to
    // ~22 deg: in gait23xx models every one of those values is negative and growing in magnitude.
    for (const char* col : {"knee_angle_r", "knee_angle_l"}) {
        const auto k = std::find(ref.columns.begin(), ref.columns.end(), col) - ref.columns.begin();
        ASSERT_LT(k, static_cast<long>(ref.columns.size())) << col;
        ASSERT_GE(ref.rows.size(), 5u);
        for (const auto& r : ref.rows) EXPECT_LT(r.at(k), 0.0) << col;
        EXPECT_LT(ref.rows.back().at(k), ref.rows.front().at(k) - 10.0) << col;  // flexing = more negative
    }
}

TEST(Mot, WritesOpenSimLayoutWithNegativeFlexion) {
    const test::TempDir tmp("mot");
    AlignedSegment a, b;
    a.rate_hz = b.rate_hz = 100.0;
    a.t0_s = 0.0;
    b.t0_s = 1.0;
    a.flags.assign(3, 0);
    b.flags.assign(2, 0);
    std::vector<AngleTrack> tracks{{&a, {}}, {&b, {}}};
    for (int i = 0; i < 3; ++i) tracks[0].angles.push_back({(10.0 + i) * kRadPerDeg});
    for (int i = 0; i < 2; ++i) tracks[1].angles.push_back({60.0 * kRadPerDeg});
    for (KneeSide side : {KneeSide::right, KneeSide::left}) {
        const std::string p = tmp.p("angles.mot");
        write_angles_mot(p, tracks, side);
        const Mot m = parse_mot(p);
        EXPECT_EQ(m.header.at(0), "angles");
        EXPECT_TRUE(has(m.header, "version=1"));
        EXPECT_TRUE(has(m.header, "nRows=5"));
        EXPECT_TRUE(has(m.header, "nColumns=2"));
        EXPECT_TRUE(has(m.header, "inDegrees=yes"));
        ASSERT_EQ(m.columns, (std::vector<std::string>{"time", side == KneeSide::right ? "knee_angle_r" : "knee_angle_l"}));
        ASSERT_EQ(m.rows.size(), 5u);
        EXPECT_NEAR(m.rows[1][0], 0.01, 1e-9);
        EXPECT_NEAR(m.rows[1][1], -11.0, 1e-7);  // 11 deg flexion -> -11
        EXPECT_NEAR(m.rows[4][0], 1.01, 1e-9);
        EXPECT_NEAR(m.rows[4][1], -60.0, 1e-7);
    }
}

TEST(Mot, OutputExtensionInAnyCaseIsAMot) {
    // "-o T.MOT" had been written as angles.csv (flexion positive) under a .MOT name, without a word.
    for (const char* p : {"a.mot", "T.MOT", "x/y.Mot", ".mot"}) EXPECT_TRUE(kneeimu::is_mot_path(p)) << p;
    for (const char* p : {"a.csv", "mot", "a.mott", "a_mot", "a.mo", ""}) EXPECT_FALSE(kneeimu::is_mot_path(p)) << p;
}
