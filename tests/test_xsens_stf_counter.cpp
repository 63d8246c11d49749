// An Xsens text export without a PacketCounter column but with SampleTimeFine counts its packets by
// the time stamps: with row numbers, lost packets shortened the time axis without a word (every
// sample after a loss was paired and timed too early) and two files were paired from their first
// rows whatever their stamps said.
#include <gtest/gtest.h>

#include <fstream>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include <fmt/format.h>

#include "kneeimu/align.hpp"
#include "kneeimu/error.hpp"
#include "kneeimu/read.hpp"
#include "kneeimu/simulate.hpp"
#include "support/command.hpp"
#include "support/sim_cases.hpp"
#include "support/temp_dir.hpp"

using namespace kneeimu;

namespace {

class XsensStf : public test::TempDirTest {
protected:
    // `rec` as an MT Manager export without its PacketCounter column, leaving out rows [from, to)
    // of `skip` and the rows before `first`.
    std::string without_counter(const std::string& name, const ImuRecording& rec, std::size_t first = 0,
                                std::pair<std::size_t, std::size_t> skip = {0, 0}) const {
        write_xsens_text(p(name + ".full"), rec);
        std::ifstream in(p(name + ".full"));
        std::ostringstream out;
        std::string line;
        std::size_t row = 0;
        bool header = false;
        while (std::getline(in, line)) {
            if (line.rfind("//", 0) == 0) {
                out << line << '\n';
                continue;
            }
            const std::string rest = line.substr(line.find('\t') + 1);  // drop PacketCounter
            if (!header) {
                header = true;
                out << rest << '\n';
                continue;
            }
            if (row >= first && !(row >= skip.first && row < skip.second)) out << rest << '\n';
            ++row;
        }
        std::ofstream(p(name), std::ios::binary) << out.str();
        return p(name);
    }
};

}  // namespace

TEST_F(XsensStf, LostPacketsAreGapsOnTheTimeStamps) {
    const SimResult sim = simulate(test::sim_config(SimMotion::Walking, 20.0, SimMounting::Upright, 2, 3));
    const ImuRecording r = read_imu(without_counter("t.txt", sim.thigh, 0, {500, 505}));
    EXPECT_EQ(r.counter_origin, CounterOrigin::time_column);
    ASSERT_EQ(r.size(), sim.thigh.size() - 5);
    EXPECT_EQ(r.counter[0], 0);
    EXPECT_EQ(r.counter[500] - r.counter[499], 6);  // five packets lost, not one row after the other
    EXPECT_EQ(r.counter.back(), static_cast<std::int64_t>(sim.thigh.size()) - 1);
    // The clock: SampleTimeFine of the first row (the simulator's counter 65000.. at 100 Hz).
    EXPECT_NEAR(r.clock_start_s, static_cast<double>(sim.thigh.counter.front()) / 100.0, 1e-9);
}

TEST_F(XsensStf, TwoFilesArePairedOnTheirTimeStamps) {
    const SimResult sim = simulate(test::sim_config(SimMotion::Walking, 20.0, SimMounting::Upright, 2, 3));
    const std::size_t late = 150;
    const ImuRecording thigh = read_imu(without_counter("t.txt", sim.thigh));
    const ImuRecording shank = read_imu(without_counter("s.txt", sim.shank, late));
    AlignTrim trim;
    const auto segs = align(thigh, shank, {}, &trim);
    ASSERT_EQ(segs.size(), 1u);
    ASSERT_EQ(segs.front().size(), sim.thigh.size() - late);
    for (std::size_t k : {std::size_t{0}, std::size_t{900}})
        EXPECT_LT((segs.front().shank_gyr_rad_s[k] - sim.shank.gyr_rad_s[k + late]).norm(), 1e-6) << k;
    EXPECT_EQ(trim.thigh_start_packets, static_cast<std::int64_t>(late));
    EXPECT_FALSE(trim.paired_from_first_rows);
}

TEST_F(XsensStf, AStampThatStepsBackIsAnError) {
    const SimResult sim = simulate(test::sim_config(SimMotion::Walking, 5.0, SimMounting::Upright, 2, 3));
    // Rows 300 and 301 exchanged in the file: the stamps go back at the second.
    const std::string path = without_counter("t.txt", sim.thigh);
    std::ifstream in(path);
    std::vector<std::string> lines;
    for (std::string l; std::getline(in, l);) lines.push_back(l);
    const std::size_t header = 5;  // four // lines and the column header
    std::swap(lines[header + 300], lines[header + 301]);
    std::ofstream out(path, std::ios::binary);
    for (const auto& l : lines) out << l << '\n';
    out.close();
    try {
        read_imu(path);
        FAIL() << "read";
    } catch (const Error& e) {
        const std::string m = e.what();
        EXPECT_NE(m.find(":" + std::to_string(header + 302) + ": SampleTimeFine"), std::string::npos) << m;
        EXPECT_NE(m.find("does not advance"), std::string::npos) << m;
    }
}

// One export with PacketCounter, one without (counted by its time stamps): different kinds share no
// time, so they are paired from their first rows, and the command says so.
TEST_F(XsensStf, APacketCounterAndTimeStampsArePairedFromTheFirstRowsWithANote) {
    const SimResult sim = simulate(test::sim_config(SimMotion::Calibration, 30.0, SimMounting::Upright, 2, 3));
    write_xsens_text(p("t.txt"), sim.thigh);
    const auto r = test::run_cli_split(fmt::format("calibrate --thigh {} --shank {} -o {}", p("t.txt"),
                                                   without_counter("s.txt", sim.shank), p("cal.json")),
                                       {.stdin_data = {}, .timeout_s = 120.0});
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_NE(r.err.find(p("t.txt") + " has a packet counter and " + p("s.txt") + " a time column or time stamps: they share no time"),
              std::string::npos)
        << r.err;
}
