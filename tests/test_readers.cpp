// Readers of every format (issue 7): detection, Xsens .mtb, Movella DOT, APDM CSV/.h5, generic
// CSV, and the CLI's --recording / --mapping inputs. Real files from ../shared where they exist,
// files written here otherwise.
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <gtest/gtest.h>

#include "support/command.hpp"
#include "support/temp_dir.hpp"
#include <hdf5.h>

#include "apdm_h5_writer.hpp"
#include "kneeimu/error.hpp"
#include "kneeimu/read.hpp"
#include "kneeimu/units.hpp"
#include "shared_data.hpp"

namespace fs = std::filesystem;
using namespace kneeimu;

namespace {


class Tmp : public test::TempDirTest {
protected:
    std::string file(const std::string& name, const std::string& content) const {
        const std::string p = (dir / name).string();
        std::ofstream(p, std::ios::binary) << content;
        return p;
    }
};

/// Runs `fn` and returns the kneeimu::Error message ("" and a test failure if none).
template <class F>
std::string error_of(F&& fn) {
    try {
        fn();
    } catch (const Error& e) {
        return e.what();
    }
    ADD_FAILURE() << "no kneeimu::Error thrown";
    return {};
}

// ---- a small Xbus / .mtb writer ----------------------------------------------------------
struct Xbus {
    std::string bytes;
    void message(std::uint8_t bid, std::uint8_t mid, const std::string& data) {
        std::string m;
        m += char(0xFA);
        m += char(bid);
        m += char(mid);
        if (data.size() >= 0xFF) {
            m += char(0xFF);
            m += char(data.size() >> 8);
            m += char(data.size() & 0xFF);
        } else {
            m += char(data.size());
        }
        m += data;
        unsigned sum = 0;
        for (std::size_t i = 1; i < m.size(); ++i) sum += static_cast<unsigned char>(m[i]);
        m += char((256 - (sum & 0xFF)) & 0xFF);
        bytes += m;
    }
};
void be(std::string& s, std::uint64_t v, int n) {
    for (int i = n - 1; i >= 0; --i) s += char((v >> (8 * i)) & 0xFF);
}
std::string packet(std::uint16_t id, const std::string& payload) {
    std::string s;
    be(s, id, 2);
    s += char(payload.size());
    return s + payload;
}
std::string vec3(const Eigen::Vector3d& v, int precision) {
    std::string s;
    for (int k = 0; k < 3; ++k) {
        if (precision == 0) {
            const float f = static_cast<float>(v[k]);
            std::uint32_t u;
            std::memcpy(&u, &f, 4);
            be(s, u, 4);
        } else if (precision == 1) {
            be(s, static_cast<std::uint32_t>(static_cast<std::int32_t>(std::llround(v[k] * 1048576.0))), 4);
        } else if (precision == 2) {
            const std::int64_t x = std::llround(v[k] * 4294967296.0);
            be(s, static_cast<std::uint32_t>(x & 0xFFFFFFFF), 4);
            be(s, static_cast<std::uint16_t>((x >> 32) & 0xFFFF), 2);
        } else {
            std::uint64_t u;
            std::memcpy(&u, &v[k], 8);
            be(s, u, 8);
        }
    }
    return s;
}
std::string config(std::uint32_t master, std::uint16_t period, const std::vector<std::uint32_t>& devs) {
    std::string c;
    be(c, master, 4);
    be(c, period, 2);
    be(c, 0, 2);          // skip factor
    be(c, 0, 2);          // syncin mode
    be(c, 0, 2);          // syncin skip
    be(c, 0, 4);          // syncin offset
    c += "2024010112000000";  // date + time
    c += std::string(64, '\0');
    be(c, devs.size(), 2);
    for (auto d : devs) {
        be(c, d, 4);
        c += std::string(16, '\0');
    }
    return c;
}

struct MtiSample {
    std::uint16_t counter;
    Eigen::Vector3d acc, gyr;
};
std::vector<MtiSample> mti_samples(int n, std::uint16_t first) {
    std::vector<MtiSample> s;
    for (int i = 0; i < n; ++i) {
        // multiples of 2^-10: exact in float32, fp12.20, fp16.32 and float64
        s.push_back({static_cast<std::uint16_t>(first + i),
                     Eigen::Vector3d(0.5 + i / 1024.0, -9.75 + i / 512.0, 1.25),
                     Eigen::Vector3d(-0.125 * i / 8.0, 3.0 - i / 1024.0, 0.0009765625 * i)});
    }
    return s;
}
std::string mti_mtb(const std::vector<MtiSample>& s, int acc_prec, int gyr_prec, bool with_config = true,
                    bool with_gyr = true, std::uint32_t stf_step = 100) {
    Xbus x;
    if (with_config) x.message(0xFF, 0x0D, config(0x03782AB1, 1152, {0x03782AB1}));
    std::uint32_t stf = 4294967000u;  // wraps during the file
    for (const auto& m : s) {
        std::string d;
        std::string c;
        be(c, m.counter, 2);
        d += packet(0x1020, c);
        std::string t;
        be(t, stf, 4);
        d += packet(0x1060, t);
        stf += stf_step;
        d += packet(static_cast<std::uint16_t>(0x4020 | acc_prec), vec3(m.acc, acc_prec));
        if (with_gyr) d += packet(static_cast<std::uint16_t>(0x8020 | gyr_prec), vec3(m.gyr, gyr_prec));
        x.message(0xFF, 0x36, d);
    }
    return x.bytes;
}

}  // namespace

// ---- detection --------------------------------------------------------------------------
TEST(Detect, SharedSampleFilesGetTheirFormat) {
    KNEEIMU_REQUIRE_SHARED("data/xsens-formats/trial031/MT_012005D6_031.mtb");
    for (const auto& e : fs::directory_iterator(test::shared_path("data/xsens-formats")))
        if (e.path().extension() == ".txt") EXPECT_EQ(detect_format(e.path().string()), ImuFormat::xsens_text) << e.path();
    EXPECT_EQ(detect_format(test::shared_path("data/xsens-formats/trial031/MT_012005D6_031.mtb")), ImuFormat::xsens_mtb);
    EXPECT_EQ(detect_format(test::shared_path("data/apdm/apdm_format7.csv")), ImuFormat::apdm_csv);
    EXPECT_EQ(detect_format(test::shared_path("data/apdm/imuData01.csv")), ImuFormat::apdm_csv);
}

TEST(Detect, OneFormatGivenAsAnotherNamesBoth) {
    KNEEIMU_REQUIRE_SHARED("data/xsens-formats/trial031/MT_012005D6_031.mtb");
    const std::string mtb = test::shared_path("data/xsens-formats/trial031/MT_012005D6_031.mtb");
    const std::string msg = error_of([&] { read_imu_as(mtb, ImuFormat::apdm_csv); });
    EXPECT_NE(msg.find("expected apdm-csv"), std::string::npos) << msg;
    EXPECT_NE(msg.find("found xsens-mtb"), std::string::npos) << msg;
    const std::string txt = test::shared_path("data/xsens-formats/test1_00B421E6.txt");
    const std::string msg2 = error_of([&] { read_imu_as(txt, ImuFormat::movella_dot_csv); });
    EXPECT_NE(msg2.find("expected movella-dot-csv, found xsens-text"), std::string::npos) << msg2;
}

TEST_F(Tmp, DetectsByContentNotName) {
    // An .mtb named .csv, a DOT CSV named .dat, and unknown binary.
    const auto s = mti_samples(3, 0);
    EXPECT_EQ(detect_format(file("x.csv", mti_mtb(s, 0, 0))), ImuFormat::xsens_mtb);
    EXPECT_EQ(detect_format(file("d.dat", "PacketCounter,SampleTimeFine,Acc_X,Acc_Y,Acc_Z,Gyr_X,Gyr_Y,Gyr_Z\n1,0,0,0,9.8,0,0,0\n")),
              ImuFormat::movella_dot_csv);
    EXPECT_EQ(detect_format(file("g.csv", "t,ax\n0,1\n")), ImuFormat::generic_csv);
    const std::string msg = error_of([&] { detect_format(file("b.bin", std::string("\x01\x02\0\x03", 4))); });
    EXPECT_NE(msg.find("binary"), std::string::npos) << msg;
}

TEST(ReadImu, XsensTextIsReadAsByReadXsensText) {
    KNEEIMU_REQUIRE_SHARED("data/xsens-formats/test1_00B421E6.txt");
    const std::string p = test::shared_path("data/xsens-formats/test1_00B421E6.txt");
    const ImuRecording a = read_imu(p), b = read_xsens_text(p);
    ASSERT_EQ(a.size(), b.size());
    EXPECT_EQ(a.counter, b.counter);
    EXPECT_EQ(a.device_id, "00B421E6");
    for (std::size_t i = 0; i < a.size(); ++i) EXPECT_EQ(a.gyr_rad_s[i], b.gyr_rad_s[i]);
    // Xsens text is rad/s: a deg/s claim is a wrong unit
    ReadOptions o;
    o.gyr_unit = "deg/s";
    const std::string msg = error_of([&] { read_imu(p, o); });
    EXPECT_NE(msg.find("rad/s"), std::string::npos) << msg;
}

// ---- Xsens .mtb ------------------------------------------------------------------------
TEST(Mtb, Trial031AwindaAgreesWithItsTextExports) {
    KNEEIMU_REQUIRE_SHARED("data/xsens-formats/trial031/MT_012005D6_031.mtb");
    const std::string dir = test::shared_path("data/xsens-formats/trial031/");
    const FileSummary s = probe_imu(dir + "MT_012005D6_031.mtb");
    EXPECT_EQ(s.format, ImuFormat::xsens_mtb);
    ASSERT_EQ(s.devices.size(), 5u);
    std::vector<std::string> ids;
    for (const auto& d : s.devices) {
        ids.push_back(d.device_id);
        const ImuRecording t = read_xsens_text(dir + "MT_012005D6_031-000_" + d.device_id + ".txt");
        EXPECT_FALSE(d.readable);
        EXPECT_DOUBLE_EQ(d.rate_hz, t.rate_hz) << d.device_id;
        // A text sample is the difference of two snapshots: one frame more than rows.
        EXPECT_EQ(d.samples, t.size() + 1) << d.device_id;
        EXPECT_EQ((d.first_counter + 1) % 65536, t.counter.front()) << d.device_id;
        EXPECT_EQ(d.last_counter % 65536, t.counter.back() % 65536) << d.device_id;
        std::size_t text_lost = 0;
        for (std::size_t i = 1; i < t.size(); ++i) text_lost += std::size_t(t.counter[i] - t.counter[i - 1] - 1);
        EXPECT_EQ(d.lost_packets, text_lost) << d.device_id;
    }
    std::sort(ids.begin(), ids.end());
    EXPECT_EQ(ids, (std::vector<std::string>{"00B421AF", "00B42263", "00B42268", "00B42279", "00B4227B"}));
    ReadOptions o;
    o.device = "00B421AF";
    const std::string msg = error_of([&] { read_imu(dir + "MT_012005D6_031.mtb", o); });
    EXPECT_NE(msg.find("AwindaSnapshot"), std::string::npos) << msg;
    EXPECT_NE(msg.find("export text"), std::string::npos) << msg;
}

TEST_F(Tmp, MtbEveryPrecisionReadsBackExactly) {
    const auto s = mti_samples(40, 65520);  // counter wraps 65535 -> 0
    for (int ap = 0; ap < 4; ++ap) {
        const int gp = 3 - ap;
        const std::string p = file("mti" + std::to_string(ap) + ".mtb", mti_mtb(s, ap, gp));
        const ImuRecording r = read_imu(p);
        ASSERT_EQ(r.size(), s.size());
        EXPECT_EQ(r.device_id, "03782AB1");
        EXPECT_DOUBLE_EQ(r.rate_hz, 100.0);  // 115200 / 1152
        for (std::size_t i = 0; i < s.size(); ++i) {
            EXPECT_EQ(r.counter[i], 65520 + std::int64_t(i));
            EXPECT_EQ(r.acc_m_s2[i], s[i].acc) << "precision " << ap << " row " << i;
            EXPECT_EQ(r.gyr_rad_s[i], s[i].gyr) << "precision " << gp << " row " << i;
        }
    }
}

TEST_F(Tmp, MtbWithoutConfigurationTakesRateFromSampleTimeFine) {
    const auto s = mti_samples(20, 7);
    const ImuRecording r = read_imu(file("noconf.mtb", mti_mtb(s, 0, 1, false, true, 25)));  // 25 ticks = 400 Hz
    EXPECT_NEAR(r.rate_hz, 400.0, 1e-9);
    ReadOptions o;
    o.rate_hz = 100.0;
    const std::string msg = error_of([&] { read_imu(file("noconf2.mtb", mti_mtb(s, 0, 1, false, true, 25)), o); });
    EXPECT_NE(msg.find("--rate"), std::string::npos) << msg;
}

TEST_F(Tmp, MtbBadInputs) {
    const auto s = mti_samples(10, 0);
    std::string good = mti_mtb(s, 0, 0);
    // truncated: cut inside the last message
    std::string msg = error_of([&] { read_imu(file("trunc.mtb", good.substr(0, good.size() - 5))); });
    EXPECT_NE(msg.find("truncated"), std::string::npos) << msg;
    // wrong checksum: flip a data byte of the 3rd message
    std::string bad = good;
    bad[bad.size() - 10] ^= 0x01;
    msg = error_of([&] { read_imu(file("cs.mtb", bad)); });
    EXPECT_NE(msg.find("checksum"), std::string::npos) << msg;
    // missing RateOfTurn
    msg = error_of([&] { read_imu(file("nogyr.mtb", mti_mtb(s, 0, 0, true, false))); });
    EXPECT_NE(msg.find("RateOfTurn (0x8020)"), std::string::npos) << msg;
}

TEST_F(Tmp, MtbMultiDeviceNeedsAChoice) {
    Xbus x;
    x.message(0xFF, 0x0D, config(0x012005D6, 1152, {0x00B40001, 0x00B40002}));
    for (int i = 0; i < 5; ++i)
        for (std::uint8_t bid = 1; bid <= 2; ++bid) {
            std::string c;
            be(c, i, 2);
            x.message(bid, 0x36, packet(0x1020, c) + packet(0x4020, vec3(Eigen::Vector3d(bid, 0, 0), 0)) +
                                     packet(0x8020, vec3(Eigen::Vector3d(0, bid, 0), 0)));
        }
    const std::string p = file("two.mtb", x.bytes);
    const std::string msg = error_of([&] { read_imu(p); });
    EXPECT_NE(msg.find("00B40001, 00B40002"), std::string::npos) << msg;
    ReadOptions o;
    o.device = "00b40002";
    const ImuRecording r = read_imu(p, o);
    EXPECT_EQ(r.device_id, "00B40002");
    ASSERT_EQ(r.size(), 5u);
    EXPECT_EQ(r.acc_m_s2[0], Eigen::Vector3d(2, 0, 0));
}

// ---- Movella DOT -----------------------------------------------------------------------
TEST_F(Tmp, MovellaDotCsv) {
    std::string csv = "PacketCounter,SampleTimeFine,Euler_X,Euler_Y,Euler_Z,Acc_X,Acc_Y,Acc_Z,Gyr_X,Gyr_Y,Gyr_Z\n";
    for (int i = 0; i < 30; ++i) {
        const int c = i == 20 ? -1 : i;  // row 20 lost
        if (c < 0) continue;
        csv += std::to_string(4294967290u + unsigned(i)) + "," + std::to_string(1000000 + i * 16667) +
               ",1,2,3,0.5,-9.8," + (i == 5 ? "" : "1.5") + ",90,-180,45\n";
    }
    const std::string p = file("dot.csv", csv);
    EXPECT_EQ(detect_format(p), ImuFormat::movella_dot_csv);
    const ImuRecording r = read_imu(p);
    ASSERT_EQ(r.size(), 29u);
    EXPECT_NEAR(r.rate_hz, 1e6 / 16667, 1e-6);  // SampleTimeFine in microseconds
    EXPECT_NEAR(r.gyr_rad_s[0][0], std::numbers::pi / 2, 1e-12);  // deg/s -> rad/s
    EXPECT_NEAR(r.gyr_rad_s[0][1], -std::numbers::pi, 1e-12);
    EXPECT_TRUE(std::isnan(r.acc_m_s2[5][2]));
    EXPECT_EQ(r.counter[21] - r.counter[19], 3);  // one lost packet, across the uint32 wrap
    const FileSummary s = probe_imu(p);
    EXPECT_EQ(s.devices.at(0).lost_packets, 1u);
    EXPECT_EQ(s.devices.at(0).bad_values, 1u);
    ReadOptions o;
    o.gyr_unit = "rad/s";
    std::string msg = error_of([&] { read_imu(p, o); });
    EXPECT_NE(msg.find("deg/s"), std::string::npos) << msg;
    msg = error_of([&] { read_imu(file("dot2.csv", "PacketCounter,SampleTimeFine,Acc_X,Acc_Y,Acc_Z,Gyr_X,Gyr_Y\n1,0,0,0,0,0,0\n")); });
    EXPECT_NE(msg.find("Gyr_Z"), std::string::npos) << msg;
}

// The id is the first tag or address, never the product's default tag, which two sensors share (two
// such files were refused as one sensor given twice).
TEST_F(Tmp, MovellaDotIdIsTheAddressNotTheDefaultTag) {
    const std::string rows = "PacketCounter,SampleTimeFine,Acc_X,Acc_Y,Acc_Z,Gyr_X,Gyr_Y,Gyr_Z\n"
                             "0,1000000,0,0,9.8,1,2,3\n1,1016667,0,0,9.8,1,2,3\n2,1033333,0,0,9.8,1,2,3\n";
    EXPECT_EQ(read_imu(file("a.csv", "DeviceTag:,Movella DOT\nAddress: D4:22:CD:00:11:22\n" + rows)).device_id,
              "D4:22:CD:00:11:22");
    EXPECT_EQ(read_imu(file("b.csv", "DeviceTag:,Movella DOT\n" + rows)).device_id, "");
    EXPECT_EQ(read_imu(file("c.csv", "DeviceTag:,left shank\n" + rows)).device_id, "left shank");
    // A named tag before the address stays the id, as calibrations made before hold it.
    EXPECT_EQ(read_imu(file("d.csv", "DeviceTag:,left shank\nAddress: D4:22:CD:00:11:22\n" + rows)).device_id,
              "left shank");
}

// An MT Manager export saved as .csv without its // lines has a DOT's header, but SampleTimeFine in
// 10 kHz ticks (100 per packet at 100 Hz) and rad/s: read as a DOT, a 10000 Hz walk with its
// gyroscope 57 times too small. A DOT records at 120 Hz at most: such a file is an error naming why.
TEST_F(Tmp, AnMtManagerExportWithoutItsHeaderIsNotReadAsADot) {
    std::string csv = "PacketCounter,SampleTimeFine,Acc_X,Acc_Y,Acc_Z,Gyr_X,Gyr_Y,Gyr_Z\n";
    for (int i = 0; i < 50; ++i) csv += fmt::format("{},{},0.1,0.2,9.8,0.01,0.02,0.03\n", 100 + i, 6500000 + 100 * i);
    const std::string msg = error_of([&] { read_imu(file("mtm.csv", csv)); });
    EXPECT_NE(msg.find("100 Hz in 10 kHz ticks, as MT Manager"), std::string::npos) << msg;
    EXPECT_NE(msg.find("'//' header lines"), std::string::npos) << msg;
}

// ---- APDM CSV --------------------------------------------------------------------------
TEST(ApdmCsv, OldLayoutReadsEachSensorWithItsUnits) {
    KNEEIMU_REQUIRE_SHARED("data/apdm/imuData01.csv");
    const std::string p = test::shared_path("data/apdm/imuData01.csv");
    const std::string msg = error_of([&] { read_imu(p); });
    EXPECT_NE(msg.find("Static"), std::string::npos) << msg;
    EXPECT_NE(msg.find("Upper"), std::string::npos) << msg;
    ReadOptions o;
    o.device = "Upper";
    const ImuRecording r = read_imu(p, o);
    EXPECT_EQ(r.rate_hz, 128.0);
    EXPECT_EQ(r.size(), 1024u);
    // First data row of the file: Upper/Acceleration/X = -9.790337563, Upper/Angular Velocity/Y = 0
    EXPECT_DOUBLE_EQ(r.acc_m_s2[0][0], -9.790337563);
    EXPECT_DOUBLE_EQ(r.gyr_rad_s[0][0], -0.005340739);
    EXPECT_EQ(r.counter.back(), 1023);
}

TEST(ApdmCsv, Format7ByIdOrLabel) {
    KNEEIMU_REQUIRE_SHARED("data/apdm/apdm_format7.csv");
    const std::string p = test::shared_path("data/apdm/apdm_format7.csv");
    ReadOptions o;
    o.device = "right ankle";
    const ImuRecording r = read_imu(p, o);
    EXPECT_EQ(r.device_id, "5778");
    EXPECT_DOUBLE_EQ(r.acc_m_s2[0][0], -9.900204);
    EXPECT_DOUBLE_EQ(r.gyr_rad_s[0][0], -0.324717);
    EXPECT_NEAR(r.rate_hz, 128.0, 0.05);  // 7812.5 us steps
    o.device = "5718";
    EXPECT_DOUBLE_EQ(read_imu(p, o).acc_m_s2[0][0], -9.982604);
    o.device = "Left Knee";
    const std::string msg = error_of([&] { read_imu(p, o); });
    EXPECT_NE(msg.find("5778 (Right Ankle)"), std::string::npos) << msg;
}

TEST_F(Tmp, ApdmCsvUnitsRowIsHonoured) {
    const std::string p = file("apdm_deg.csv",
                               "Test Name:,t\nSample Rate:,100,Hz\n"
                               "Time,A/Acceleration/X,A/Acceleration/Y,A/Acceleration/Z,A/Angular Velocity/X,A/Angular Velocity/Y,A/Angular Velocity/Z\n"
                               "s,g,g,g,deg/s,deg/s,deg/s\n0,1,0,0,180,0,0\n0.01,1,0,0,90,0,0\n0.03,1,0,0,90,0,0\n");
    const ImuRecording r = read_imu(p);
    EXPECT_DOUBLE_EQ(r.acc_m_s2[0][0], 9.80665);
    EXPECT_DOUBLE_EQ(r.gyr_rad_s[0][0], std::numbers::pi);
    EXPECT_EQ(r.counter, (std::vector<std::int64_t>{0, 1, 3}));  // gap from the time column
}

// A 'Sample Rate:' line that contradicts the Time column (128 Hz stated, rows 10 ms apart) had been
// believed: counters from the time column at 128 Hz, so about every fourth packet invented as lost.
// Refused beyond 2 %, as the Xsens reader refuses an '// Update Rate' line against SampleTimeFine;
// a lost packet, clock drift and times rounded to milliseconds (7 and 8 ms steps at 128 Hz) still
// pass, with the stated rate.
TEST_F(Tmp, ApdmCsvSampleRateContradictingTheTimeColumnIsAnError) {
    auto apdm = [&](const std::string& name, const char* stated, double step_s, int decimals = 6) {
        std::string t = std::string("Test Name:,t\nSample Rate:,") + stated +
                        ",Hz\nTime,A/Acceleration/X,A/Acceleration/Y,A/Acceleration/Z,A/Angular Velocity/X,"
                        "A/Angular Velocity/Y,A/Angular Velocity/Z\ns,m/s^2,m/s^2,m/s^2,rad/s,rad/s,rad/s\n";
        for (int i = 0; i < 300; ++i) {
            if (i == 150) continue;  // one lost packet
            t += fmt::format("{:.{}f},9.81,0.5,-0.25,0.125,-1.5,2\n", 3.5 + i * step_s, decimals);
        }
        return file(name, t);
    };
    const std::string bad = apdm("r128.csv", "128", 0.01);
    const std::string msg = error_of([&] { read_imu(bad); });
    EXPECT_EQ(msg.rfind(bad + ":2: ", 0), 0u) << msg;
    EXPECT_NE(msg.find("the 'Sample Rate:' line states 128 Hz but the Time column advances at 100 Hz"), std::string::npos)
        << msg;
    EXPECT_NE(error_of([&] { read_imu(apdm("r50.csv", "50", 0.01)); }).find("states 50 Hz"), std::string::npos);
    EXPECT_EQ(read_imu(apdm("r100.csv", "100", 0.01)).rate_hz, 100.0);
    EXPECT_EQ(read_imu(apdm("drift.csv", "100", 1 / 100.05)).rate_hz, 100.0);  // the stated rate
    EXPECT_EQ(read_imu(apdm("ms.csv", "128", 1 / 128.0, 3)).rate_hz, 128.0);
    const ImuRecording lost = read_imu(apdm("lost.csv", "100", 0.01));
    EXPECT_EQ(lost.size(), 299u);
    EXPECT_EQ(lost.counter.back(), 299);
}

// ---- generic CSV -----------------------------------------------------------------------
TEST_F(Tmp, GenericCsvWithMappingAndUnits) {
    const std::string p = file("g.csv", "t;ax;ay;az;gx;gy;gz;extra\n0;0;0;1;90;0;0;x\n0,02;0;0;1;0;45;0;x\n0,04;0;0;NaN;0;0;-90;x\n");
    ReadOptions o;
    const std::string none = error_of([&] { read_imu(p, o); });
    EXPECT_NE(none.find("--columns"), std::string::npos) << none;
    o.columns = "time=t,acc_x=ax,acc_y=ay,acc_z=az,gyr_x=gx,gyr_y=gy,gyr_z=gz";
    o.gyr_unit = "deg/s";
    o.acc_unit = "g";
    const ImuRecording r = read_imu(p, o);
    ASSERT_EQ(r.size(), 3u);
    EXPECT_NEAR(r.rate_hz, 50.0, 1e-9);
    EXPECT_DOUBLE_EQ(r.acc_m_s2[0][2], 9.80665);
    EXPECT_DOUBLE_EQ(r.gyr_rad_s[0][0], 90 * kRadPerDeg);
    EXPECT_DOUBLE_EQ(r.gyr_rad_s[2][2], -90 * kRadPerDeg);
    EXPECT_TRUE(std::isnan(r.acc_m_s2[2][2]));
    o.columns = "time=t,acc_x=ax,acc_y=ay,acc_z=az,gyr_x=gx,gyr_y=gy,gyr_z=GZ_missing";
    const std::string msg = error_of([&] { read_imu(p, o); });
    EXPECT_NE(msg.find("GZ_missing"), std::string::npos) << msg;
    o.columns = "time=t,acc_x=ax,acc_y=ay,acc_z=az,gyr_x=gx,gyr_y=gy,gyr_z=gz";
    o.gyr_unit = "rpm";
    EXPECT_NE(error_of([&] { read_imu(p, o); }).find("rpm"), std::string::npos);
}

// ---- APDM .h5 --------------------------------------------------------------------------
namespace {
using kneeimu::test::h5_sensor;
std::string write_h5(const fs::path& p, bool shank_gyr) {
    hid_t f = H5Fcreate(p.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
    hid_t s = H5Gcreate2(f, "Sensors", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    h5_sensor(s, "1234", "Right Upper Leg", 50, true, 0.5);
    h5_sensor(s, "5678", "Right Lower Leg", 50, shank_gyr, -0.25);
    H5Gclose(s);
    H5Fclose(f);
    return p.string();
}
}  // namespace

TEST_F(Tmp, ApdmH5ByLabel) {
    const std::string p = write_h5(dir / "opal.h5", true);
    EXPECT_EQ(detect_format(p), ImuFormat::apdm_h5);
    ReadOptions o;
    o.device = "Right Lower Leg";
    const ImuRecording r = read_imu(p, o);
    EXPECT_EQ(r.device_id, "5678");
    ASSERT_EQ(r.size(), 50u);
    EXPECT_NEAR(r.rate_hz, 1e6 / 7813, 1e-6);
    EXPECT_DOUBLE_EQ(r.gyr_rad_s[10][0], -0.25);
    EXPECT_DOUBLE_EQ(r.gyr_rad_s[10][1], 0.1);
    EXPECT_DOUBLE_EQ(r.acc_m_s2[10][0], 1.0);
    EXPECT_EQ(r.counter.back(), 49);
    const FileSummary s = probe_imu(p);
    ASSERT_EQ(s.devices.size(), 2u);
    EXPECT_EQ(s.devices[0].label, "Right Upper Leg");
    const std::string msg = error_of([&] { read_imu(write_h5(dir / "nogyr.h5", false), o); });
    EXPECT_NE(msg.find("Gyroscope"), std::string::npos) << msg;
}

// ---- CLI: --recording / --mapping / info --------------------------------------------------
namespace {
using CliRun = test::CommandResult;
CliRun run(const std::string& args) { return test::run_cli(args); }
}  // namespace

TEST_F(Tmp, CliRecordingAndMappingErrors) {
    KNEEIMU_REQUIRE_SHARED("data/xsens-formats/trial031/MT_012005D6_031.mtb");
    const std::string prefix = test::shared_path("data/xsens-formats/trial031/MT_012005D6_031");
    const std::string out = (dir / "c.json").string();
    CliRun r = run("calibrate --recording " + prefix + " --thigh-id 00B4227B --shank-id 00B4FFFF -o " + out);
    EXPECT_EQ(r.status, 1) << r.out;
    EXPECT_NE(r.out.find("00B4FFFF"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("00B421AF, 00B42263, 00B42268, 00B42279, 00B4227B"), std::string::npos) << r.out;
    r = run("calibrate --recording " + prefix + " --thigh x.txt --thigh-id 00B4227B --shank-id 00B421AF -o " + out);
    EXPECT_EQ(r.status, 2);  // options that do not go together: a command-line error
    EXPECT_NE(r.out.find("not both"), std::string::npos) << r.out;
    r = run("calibrate -o " + out);
    EXPECT_EQ(r.status, 2);
    EXPECT_NE(r.out.find("no input"), std::string::npos) << r.out;
    const std::string map = file("map.txt", "# trial031\nthigh=00B4227B\nshank = 00B4FFFE\n");
    r = run("calibrate --recording " + prefix + " --mapping " + map + " -o " + out);
    EXPECT_NE(r.out.find("no shank device 00B4FFFE"), std::string::npos) << r.out;
}

TEST_F(Tmp, CliRecordingReadsTheRightFiles) {
    KNEEIMU_REQUIRE_SHARED("data/xsens-formats/trial031/MT_012005D6_031.mtb");
    const std::string prefix = test::shared_path("data/xsens-formats/trial031/MT_012005D6_031");
    // Whatever calibration concludes on this slow movement, reading must succeed: no read error.
    const std::string map = file("map.json", "{\"thigh\": \"00B4227B\", \"shank\": \"00B421AF\", \"recording\": \"" +
                                                 prefix + "\"}");
    const CliRun r = run("calibrate --mapping " + map + " -o " + (dir / "c.json").string());
    EXPECT_EQ(r.out.find("no such file"), std::string::npos) << r.out;
    EXPECT_EQ(r.out.find("device"), std::string::npos) << r.out;
    EXPECT_NE(r.status, 2) << r.out;
}

TEST_F(Tmp, CliInfoJson) {
    const auto s = mti_samples(12, 100);
    const std::string p = file("mti.mtb", mti_mtb(s, 0, 0));
    const CliRun r = run("info --json " + p);
    EXPECT_EQ(r.status, 0) << r.out;
    EXPECT_NE(r.out.find("\"format\": \"xsens-mtb\""), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("\"device_id\": \"03782AB1\""), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("\"samples\": 12"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("\"rate_hz\": 100"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("\"lost_packets\": 0"), std::string::npos) << r.out;
    const CliRun bad = run("info " + file("junk.bin", std::string("\x01\0\x02", 3)));
    EXPECT_EQ(bad.status, 1) << bad.out;
}

// ---- info on exports lacking what kneeimu needs (issue 15.3) ---------------------------------

namespace {
const std::string kHeaderRate = "// Update Rate: 50.0Hz\n";
std::string export_rows(const std::string& header, int rows, bool with_gyr, int first_counter = 100, int skip = -1) {
    std::string t = header + "PacketCounter\tAcc_X\tAcc_Y\tAcc_Z" + (with_gyr ? "\tGyr_X\tGyr_Y\tGyr_Z" : "") +
                    "\tQuat_q0\tQuat_q1\tQuat_q2\tQuat_q3\n";
    for (int k = 0; k < rows; ++k) {
        if (k == skip) continue;
        t += std::to_string(first_counter + k) + "\t0.1\t0.2\t9.8" + (with_gyr ? "\t0.01\t0.02\t0.03" : "") +
             "\t1\t0\t0\t0\n";
    }
    return t;
}
}  // namespace

TEST_F(Tmp, InfoShowsWhatAnExportWithoutGyroscopeHolds) {
    const std::string p = file("nogyr_00B421AF.txt", export_rows(kHeaderRate, 20, false, 100, 7));
    EXPECT_THROW(read_imu(p), Error);  // the reader still refuses it
    const FileSummary s = probe_imu(p);
    ASSERT_EQ(s.devices.size(), 1u);
    const DeviceSummary& d = s.devices[0];
    EXPECT_FALSE(d.readable);
    EXPECT_EQ(d.device_id, "00B421AF");
    EXPECT_EQ(d.samples, 19u);
    EXPECT_EQ(d.first_counter, 100);
    EXPECT_EQ(d.last_counter, 119);
    EXPECT_EQ(d.lost_packets, 1u);
    EXPECT_DOUBLE_EQ(d.rate_hz, 50.0);
    EXPECT_EQ(d.rate_origin, "the '// Update Rate' line");
    EXPECT_NEAR(d.duration_s, 19.0 / 50.0, 1e-12);
    const std::vector<std::string> want{"PacketCounter", "Acc_X,Acc_Y,Acc_Z [m/s^2]", "Quat_q0,Quat_q1,Quat_q2,Quat_q3"};
    EXPECT_EQ(d.channels, want);
    EXPECT_NE(d.note.find("no gyroscope columns"), std::string::npos) << d.note;
    EXPECT_NE(d.note.find("Rate of Turn"), std::string::npos) << d.note;
    EXPECT_EQ(d.note.find("sample rate ("), std::string::npos) << d.note;  // the rate is there
}

TEST_F(Tmp, InfoReadsOnlyPacketCountersTheReaderWouldRead) {
    // Found by fuzz_read_imu (UBSan: a NaN converted to an integer). A counter field the reader
    // would refuse ("nan", "1e300", "-3", "7.5") is no counter here either: skipped, so the first
    // and last counters are those of the readable rows, and the other rows still count as samples.
    std::string t = export_rows(kHeaderRate, 8, false, 100);
    for (const char* bad : {"nan", "1e300", "-3", "7.5"}) t.insert(t.find("\n103\t") + 1, std::string(bad) + "\t0.1\t0.2\t9.8\t1\t0\t0\t0\n");
    t += "inf\t0.1\t0.2\t9.8\t1\t0\t0\t0\n";
    const FileSummary s = probe_imu(file("badcounters_00B421AF.txt", t));
    ASSERT_EQ(s.devices.size(), 1u);
    const DeviceSummary& d = s.devices[0];
    EXPECT_FALSE(d.readable);
    EXPECT_EQ(d.samples, 13u);
    EXPECT_EQ(d.first_counter, 100);
    EXPECT_EQ(d.last_counter, 107);
    EXPECT_EQ(d.lost_packets, 0u);  // 8 counters span 8 packets; 13 rows is more, so no loss is claimed
}

TEST_F(Tmp, InfoNamesAMissingRateAndTellsWhereTheGivenOneCameFrom) {
    const std::string p = file("norate_00B421AF.txt", export_rows("", 10, true));
    const FileSummary s = probe_imu(p);
    ASSERT_EQ(s.devices.size(), 1u);
    EXPECT_FALSE(s.devices[0].readable);
    EXPECT_EQ(s.devices[0].samples, 10u);
    EXPECT_NE(s.devices[0].note.find("--rate HZ"), std::string::npos) << s.devices[0].note;
    EXPECT_EQ(s.devices[0].note.find("gyroscope"), std::string::npos) << s.devices[0].note;
    ReadOptions o;
    o.rate_hz = 100.0;
    const FileSummary g = probe_imu(p, o);
    ASSERT_EQ(g.devices.size(), 1u);
    EXPECT_TRUE(g.devices[0].readable);
    EXPECT_EQ(g.devices[0].rate_origin, "--rate");  // not "file"
    const FileSummary h = probe_imu(file("rate_00B421AF.txt", export_rows(kHeaderRate, 10, true)));
    EXPECT_EQ(h.devices[0].rate_origin, "the '// Update Rate' line");
    EXPECT_EQ(h.devices[0].channels.size(), 4u);  // counter, acc, gyr, quaternion: all the file holds
}

TEST_F(Tmp, InfoStillRefusesABrokenExport) {
    // Nothing is missing, a row is broken: the reader's error (with its line) is the answer.
    std::string t = export_rows(kHeaderRate, 10, true);
    t.insert(t.find("\n105\t") + 1, "104x\tfoo\n");
    const std::string p = file("broken_00B421AF.txt", t);
    const std::string msg = error_of([&] { probe_imu(p); });
    EXPECT_NE(msg.find(p + ":"), std::string::npos) << msg;
}

TEST(XsensSharedInfo, EveryExportInTheSharedFolderShowsWhatItHolds) {
    KNEEIMU_REQUIRE_SHARED("data/xsens-formats/MT2022_ACC_00B42D4B.txt");
    std::size_t n = 0;
    for (const auto& e : fs::directory_iterator(test::shared_path("data/xsens-formats"))) {
        if (e.path().extension() != ".txt") continue;
        ++n;
        FileSummary s;
        ASSERT_NO_THROW(s = probe_imu(e.path().string())) << e.path();
        ASSERT_EQ(s.devices.size(), 1u) << e.path();
        EXPECT_GT(s.devices[0].samples, 0u) << e.path();
        EXPECT_FALSE(s.devices[0].channels.empty()) << e.path();
        if (!s.devices[0].readable) EXPECT_NE(s.devices[0].note.find("missing: "), std::string::npos) << e.path();
    }
    EXPECT_GE(n, 10u);
}
