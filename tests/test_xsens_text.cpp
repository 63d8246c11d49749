// Tests of the reading stage: every shared MT Manager export, and written edge cases.
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>
#include <thread>

#include <sys/stat.h>

#include <fmt/format.h>
#include <gtest/gtest.h>

#include "support/temp_dir.hpp"

#include "kneeimu/error.hpp"
#include "kneeimu/read.hpp"
#include "shared_data.hpp"

namespace fs = std::filesystem;
using kneeimu::Error;
using kneeimu::ImuRecording;
using kneeimu::read_xsens_text;
using kneeimu::XsensReadOptions;
using kneeimu::XsensTextReader;
using kneeimu::ImuRow;

namespace {

const std::string kFormats = "data/xsens-formats/";

std::string shared(const std::string& rel) { return kneeimu::test::shared_path(rel); }

/// A fresh directory (the shared fixture) with a file writer.
class TempDir : public kneeimu::test::TempDirTest {
protected:
    std::string write(const std::string& name, const std::string& content) {
        kneeimu::test::write_file(p(name), content);
        return p(name);
    }
};

/// Runs `f`, expects kneeimu::Error, returns it (fails the test if nothing or something else is thrown).
template <class F>
Error expect_error(F&& f) {
    try {
        f();
    } catch (const Error& e) {
        return e;
    } catch (const std::exception& e) {
        ADD_FAILURE() << "expected kneeimu::Error, got std::exception: " << e.what();
        return Error("", "");
    }
    ADD_FAILURE() << "expected kneeimu::Error, nothing was thrown";
    return Error("", "");
}

bool contains(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

void expect_vec(const Eigen::Vector3d& v, double x, double y, double z) {
    EXPECT_DOUBLE_EQ(v.x(), x);
    EXPECT_DOUBLE_EQ(v.y(), y);
    EXPECT_DOUBLE_EQ(v.z(), z);
}

void expect_contiguous(const ImuRecording& r) {
    for (std::size_t i = 1; i < r.size(); ++i) ASSERT_EQ(r.counter[i], r.counter[i - 1] + 1) << "row " << i;
}

const char* kOldHeader =
    "// Start Time: Unknown\n// Update Rate: 100.0Hz\n// Filter Profile: human (46.1)\n"
    "// Firmware Version: 4.4.0\n";
const char* kColumns = "PacketCounter\tSampleTimeFine\tAcc_X\tAcc_Y\tAcc_Z\tGyr_X\tGyr_Y\tGyr_Z\n";

}  // namespace

// ---------------------------------------------------------------------------------------------
// Shared MT Manager exports

TEST(XsensShared, OldHeaderZeroPaddedCounter) {
    KNEEIMU_REQUIRE_SHARED(kFormats + "MT46_01-000_00B42D4D.txt");
    const auto r = read_xsens_text(shared(kFormats + "MT46_01-000_00B42D4D.txt"));
    ASSERT_EQ(r.size(), 5u);
    EXPECT_EQ(r.counter.front(), 4097);  // written "04097"
    EXPECT_EQ(r.counter.back(), 4101);
    expect_contiguous(r);
    EXPECT_DOUBLE_EQ(r.rate_hz, 100.0);
    EXPECT_EQ(r.device_id, "00B42D4D");  // from the file name: the old header has no DeviceId
    expect_vec(r.acc_m_s2[0], 9.645108, 0.128211, -1.834658);
    expect_vec(r.gyr_rad_s[0], 0.024471, 0.002012, 0.007768);
    expect_vec(r.gyr_rad_s[2], 0.019333, 0.001887, -0.000289);
    EXPECT_EQ(r.line.front(), 6u);
    EXPECT_EQ(r.line.back(), 10u);
    EXPECT_EQ(r.source, shared(kFormats + "MT46_01-000_00B42D4D.txt"));
}

TEST(XsensShared, OldHeaderSecondSensor) {
    KNEEIMU_REQUIRE_SHARED(kFormats + "MT46_01-000_00B42D4E.txt");
    const auto r = read_xsens_text(shared(kFormats + "MT46_01-000_00B42D4E.txt"));
    ASSERT_EQ(r.size(), 5u);
    EXPECT_EQ(r.counter.front(), 4097);
    expect_vec(r.acc_m_s2[0], 4.707445, 4.697718, 7.265665);
    expect_vec(r.gyr_rad_s[4], 0.001193, -0.003765, -0.002854);
    EXPECT_EQ(r.device_id, "00B42D4E");
}

TEST(XsensShared, OldHeaderWithoutSampleTimeFine) {
    KNEEIMU_REQUIRE_SHARED(kFormats + "test1_00B421E6.txt");
    const auto r = read_xsens_text(shared(kFormats + "test1_00B421E6.txt"));
    ASSERT_EQ(r.size(), 3u);
    EXPECT_EQ(r.counter.front(), 20117);
    EXPECT_DOUBLE_EQ(r.rate_hz, 100.0);
    expect_vec(r.acc_m_s2[0], -4.327086, -1.112642, 8.736548);
    expect_vec(r.gyr_rad_s[0], -0.000167, 0.004846, 0.003427);
    EXPECT_EQ(r.line.front(), 7u);  // five // lines, header on line 6
}

TEST(XsensShared, NewHeaderNanFieldsNeedRate) {
    const std::string rel = kFormats + "MT2022_ACC_GYRO_ROT_ALL_TAB_NAN_00B42D4B.txt";
    KNEEIMU_REQUIRE_SHARED(rel);
    // No Update Rate line and SampleTimeFine is NaN throughout: the rate cannot be known.
    const Error e = expect_error([&] { read_xsens_text(shared(rel)); });
    EXPECT_EQ(e.where(), shared(rel));
    EXPECT_EQ(e.reason(), "sample rate unknown: the file has no '// Update Rate' line and no SampleTimeFine; "
                          "give it with --rate HZ");

    XsensReadOptions opt;
    opt.rate_hz = 100.0;
    const auto r = read_xsens_text(shared(rel), opt);
    ASSERT_EQ(r.size(), 5u);
    EXPECT_DOUBLE_EQ(r.rate_hz, 100.0);
    EXPECT_EQ(r.device_id, "00B42D4B");
    EXPECT_EQ(r.counter.front(), 51400);
    EXPECT_TRUE(std::isnan(r.acc_m_s2[0].x())) << "a NaN field must stay NaN, not become 0";
    EXPECT_DOUBLE_EQ(r.acc_m_s2[0].y(), -0.040975);
    EXPECT_DOUBLE_EQ(r.acc_m_s2[0].z(), 9.922524);
    expect_vec(r.gyr_rad_s[0], 0.003078, 0.004280, 0.002706);
    expect_vec(r.acc_m_s2[1], 0.057993, 0.007234, 9.938693);
    EXPECT_EQ(r.line.front(), 14u);
}

TEST(XsensShared, CommaSemicolonSpaceAndTabReadTheSame) {
    const std::string names[] = {"MT2022_ACC_GYRO_ROT_MAT_COMMA_00B42D4B.txt",
                                 "MT2022_ACC_GYRO_ROT_MAT_SEMICOLON_00B42D4B.txt",
                                 "MT2022_ACC_GYRO_ROT_MAT_SPACE_00B42D4B.txt"};
    for (const auto& n : names) KNEEIMU_REQUIRE_SHARED(kFormats + n);
    XsensReadOptions opt;
    opt.rate_hz = 100.0;
    const auto ref = read_xsens_text(shared(kFormats + names[0]), opt);
    ASSERT_EQ(ref.size(), 5u);
    expect_vec(ref.acc_m_s2[0], 0.074225, -0.040975, 9.922524);
    expect_vec(ref.gyr_rad_s[0], 0.003078, 0.004280, 0.002706);
    expect_vec(ref.gyr_rad_s[4], 0.002574, 0.006178, -0.001358);
    for (const auto& n : names) {
        SCOPED_TRACE(n);
        const auto r = read_xsens_text(shared(kFormats + n), opt);
        ASSERT_EQ(r.size(), ref.size());
        EXPECT_EQ(r.device_id, "00B42D4B");
        for (std::size_t i = 0; i < r.size(); ++i) {
            EXPECT_EQ(r.counter[i], 51400 + static_cast<std::int64_t>(i));
            EXPECT_EQ(r.acc_m_s2[i], ref.acc_m_s2[i]);
            EXPECT_EQ(r.gyr_rad_s[i], ref.gyr_rad_s[i]);
        }
        // The tab file with NaN has the same values from row 2 on (row 1 Acc_X is NaN there).
    }
    const auto tab = read_xsens_text(shared(kFormats + "MT2022_ACC_GYRO_ROT_ALL_TAB_NAN_00B42D4B.txt"), opt);
    for (std::size_t i = 1; i < tab.size(); ++i) {
        EXPECT_EQ(tab.acc_m_s2[i], ref.acc_m_s2[i]);
        EXPECT_EQ(tab.gyr_rad_s[i], ref.gyr_rad_s[i]);
    }
}

TEST(XsensShared, NewHeaderEuler) {
    const std::string rel = kFormats + "MT2022_ACC_GYRO_ROT_EULER_TAB_00B42D4F.txt";
    KNEEIMU_REQUIRE_SHARED(rel);
    EXPECT_TRUE(contains(expect_error([&] { read_xsens_text(shared(rel)); }).reason(), "sample rate unknown"));
    XsensReadOptions opt;
    opt.rate_hz = 100.0;
    const auto r = read_xsens_text(shared(rel), opt);
    ASSERT_EQ(r.size(), 5u);
    EXPECT_EQ(r.device_id, "00B42D4F");
    expect_vec(r.acc_m_s2[1], 0.026610, 0.010900, 10.002911);
    expect_vec(r.gyr_rad_s[1], 0.003273, -0.000530, 0.004671);
}

TEST(XsensShared, NewHeaderWithoutSampleTimeFineColumn) {
    const std::string rel = kFormats + "MT_01200454_000-000_00B40DE4.txt";
    KNEEIMU_REQUIRE_SHARED(rel);
    EXPECT_TRUE(contains(expect_error([&] { read_xsens_text(shared(rel)); }).reason(), "sample rate unknown"));
    XsensReadOptions opt;
    opt.rate_hz = 60.0;
    const auto r = read_xsens_text(shared(rel), opt);
    ASSERT_EQ(r.size(), 4u);
    EXPECT_DOUBLE_EQ(r.rate_hz, 60.0);
    EXPECT_EQ(r.counter.front(), 3027);  // "03027"
    EXPECT_EQ(r.device_id, "00B40DE4");
    expect_vec(r.acc_m_s2[0], 8.880785, 2.105674, 4.022115);
    expect_vec(r.gyr_rad_s[0], 0.370528, -0.113409, 0.276881);
}

TEST(XsensShared, FilesWithoutGyroscopeAreRefused) {
    const std::string names[] = {"MT2022_ACC_00B42D4B.txt", "MT_01200312-002-000_00B474BA.txt",
                                 "MT_012005D6-000_sit_to_stand-000_00B421ED.txt"};
    const std::string expected =
        "no gyroscope columns (Gyr_X, Gyr_Y, Gyr_Z): kneeimu needs acceleration and angular rate; re-export "
        "from MT Manager with 'Rate of Turn' enabled";
    for (const auto& n : names) {
        SCOPED_TRACE(n);
        KNEEIMU_REQUIRE_SHARED(kFormats + n);
        const Error e = expect_error([&] { read_xsens_text(shared(kFormats + n)); });
        EXPECT_EQ(e.where(), shared(kFormats + n));
        EXPECT_EQ(e.reason(), expected);
    }
}

TEST(XsensShared, Trial031AllSensors) {
    const std::string names[] = {"MT_012005D6_031-000_00B421AF.txt", "MT_012005D6_031-000_00B42263.txt",
                                 "MT_012005D6_031-000_00B42268.txt", "MT_012005D6_031-000_00B42279.txt",
                                 "MT_012005D6_031-000_00B4227B.txt"};
    for (const auto& n : names) {
        SCOPED_TRACE(n);
        const std::string rel = kFormats + "trial031/" + n;
        KNEEIMU_REQUIRE_SHARED(rel);
        const auto r = read_xsens_text(shared(rel));
        EXPECT_DOUBLE_EQ(r.rate_hz, 100.0);
        EXPECT_EQ(r.device_id, n.substr(20, 8));
        EXPECT_TRUE(r.counter.front() == 3583 || r.counter.front() == 3584) << r.counter.front();
        EXPECT_EQ(r.counter.back(), 6951);
        EXPECT_EQ(r.size(), static_cast<std::size_t>(6951 - r.counter.front() + 1));
        expect_contiguous(r);
        for (std::size_t i = 0; i < r.size(); ++i)
            ASSERT_TRUE(r.acc_m_s2[i].allFinite() && r.gyr_rad_s[i].allFinite()) << "row " << i;
    }
    const auto shank = read_xsens_text(shared(kFormats + "trial031/" + names[0]));
    expect_vec(shank.acc_m_s2[0], 3.030769, 5.254238, -7.714005);
    expect_vec(shank.gyr_rad_s[0], 0.005991, -0.032133, 0.022713);
    expect_vec(shank.gyr_rad_s.back(), 0.392058, 0.353193, -0.712047);
    EXPECT_EQ(shank.line.back(), 3375u);
}

TEST(XsensShared, NeuraWalkLeft) {
    const std::string dir = "data/neura-walk-left/";
    const std::string names[] = {"S02-Trial-Walk-1-000_00B40C45.txt", "S02-Trial-Walk-1-000_00B40C44.txt",
                                 "S02-Trial-Walk-1-000_00B40BA5.txt"};
    for (const auto& n : names) {
        SCOPED_TRACE(n);
        KNEEIMU_REQUIRE_SHARED(dir + n);
        const auto r = read_xsens_text(shared(dir + n));
        EXPECT_EQ(r.size(), 2503u);
        EXPECT_EQ(r.counter.front(), 27626);
        EXPECT_EQ(r.counter.back(), 30128);
        expect_contiguous(r);
        EXPECT_DOUBLE_EQ(r.rate_hz, 100.0);
        EXPECT_EQ(r.device_id, n.substr(21, 8));
    }
    const auto thigh = read_xsens_text(shared(dir + names[0]));
    expect_vec(thigh.acc_m_s2[0], 9.742626, -1.040498, -1.103610);
    expect_vec(thigh.gyr_rad_s[0], 0.012095, 0.031404, -0.003602);
    expect_vec(thigh.acc_m_s2[1], 9.738562, -1.019879, -1.113050);
}

TEST(XsensShared, RateOptionMustAgreeWithFile) {
    const std::string rel = kFormats + "MT46_01-000_00B42D4D.txt";
    KNEEIMU_REQUIRE_SHARED(rel);
    XsensReadOptions opt;
    opt.rate_hz = 100.5;  // within 1%: accepted, the file's value is used
    EXPECT_DOUBLE_EQ(read_xsens_text(shared(rel), opt).rate_hz, 100.0);
    opt.rate_hz = 50.0;
    const Error e = expect_error([&] { read_xsens_text(shared(rel), opt); });
    EXPECT_EQ(e.where(), shared(rel) + ":2");
    EXPECT_TRUE(contains(e.reason(), "100 Hz")) << e.what();
    EXPECT_TRUE(contains(e.reason(), "50 Hz")) << e.what();
}

// ---------------------------------------------------------------------------------------------
// Written files

using XsensFile = TempDir;

TEST_F(XsensFile, CounterWrapsAt65536) {
    const std::string p = write("wrap.txt", std::string(kOldHeader) + kColumns +
                                                "65534\t\t1\t2\t3\t4\t5\t6\n"
                                                "65535\t\t1\t2\t3\t4\t5\t6\n"
                                                "00000\t\t1\t2\t3\t4\t5\t6\n"
                                                "00002\t\t1\t2\t3\t4\t5\t6\n");
    const auto r = read_xsens_text(p);
    ASSERT_EQ(r.size(), 4u);
    EXPECT_EQ(r.counter, (std::vector<std::int64_t>{65534, 65535, 65536, 65538}));
    EXPECT_EQ(r.line, (std::vector<std::size_t>{6, 7, 8, 9}));
    EXPECT_EQ(r.device_id, "");
}

TEST_F(XsensFile, RepeatedCounterIsAnError) {
    const std::string p = write("rep.txt", std::string(kOldHeader) + kColumns +
                                               "00010\t\t1\t2\t3\t4\t5\t6\n"
                                               "00011\t\t1\t2\t3\t4\t5\t6\n"
                                               "00011\t\t1\t2\t3\t4\t5\t6\n");
    const Error e = expect_error([&] { read_xsens_text(p); });
    EXPECT_EQ(e.where(), p + ":8");
    EXPECT_TRUE(contains(e.reason(), "PacketCounter 00011 repeats")) << e.what();
}

TEST_F(XsensFile, CounterGoingBackIsAnErrorNotAWrap) {
    // Two rows swapped (999, 1001, 1000, 1002): the step 1001 -> 1000 was read as a wrap of 65535
    // packets, so the trial's common range ended there and the rest was dropped without a word.
    std::string rows;
    for (int c : {998, 999, 1001, 1000, 1002}) rows += std::to_string(c) + "\t\t1\t2\t3\t4\t5\t6\n";
    const std::string p = write("swap.txt", std::string(kOldHeader) + kColumns + rows);
    const Error e = expect_error([&] { read_xsens_text(p); });
    EXPECT_EQ(e.where(), p + ":9");
    EXPECT_TRUE(contains(e.reason(), "PacketCounter 1000 is 1 behind the counter 1001 of line 8: rows out of order"))
        << e.what();
    // Half the range forward is still a gap (32767 packets lost), just over it is a step back.
    for (const auto& [next, ok] : {std::pair{32768 + 10, true}, std::pair{32769 + 10, false}}) {
        const std::string q = write("far.txt", std::string(kOldHeader) + kColumns + "00010\t\t1\t2\t3\t4\t5\t6\n" +
                                                   std::to_string(next) + "\t\t1\t2\t3\t4\t5\t6\n");
        if (ok) {
            EXPECT_EQ(read_xsens_text(q).counter, (std::vector<std::int64_t>{10, next}));
        } else {
            EXPECT_TRUE(contains(expect_error([&] { read_xsens_text(q); }).reason(), "is 32767 behind")) << next;
        }
    }
}

TEST_F(XsensFile, AllZeroAccelerationIsAPlaceholderNotAMeasurement) {
    // Rows of zeros (a DOT export's first row, a logger's padding) had been read as measurements:
    // 56 deg errors in a walk. Acc (0,0,0) is a bad value; its gyr too when that is (0,0,0) as well.
    const std::string p = write("zeros.txt", std::string(kOldHeader) + kColumns +
                                                 "00010\t\t0\t0\t9.81\t0\t0\t0\n"      // a real still row
                                                 "00011\t\t0\t0\t0\t0\t0\t0\n"         // padding
                                                 "00012\t\t0\t0\t0\t0.5\t0\t0\n"       // acc only
                                                 "00013\t\t0\t0\t-0\t0.5\t0\t0\n");    // -0 is 0 too
    const auto r = read_xsens_text(p);
    ASSERT_EQ(r.size(), 4u);
    EXPECT_EQ(r.acc_m_s2[0], Eigen::Vector3d(0, 0, 9.81));
    EXPECT_EQ(r.gyr_rad_s[0], Eigen::Vector3d::Zero());
    EXPECT_TRUE(r.acc_m_s2[1].array().isNaN().all());
    EXPECT_TRUE(r.gyr_rad_s[1].array().isNaN().all());
    EXPECT_TRUE(r.acc_m_s2[2].array().isNaN().all());
    EXPECT_EQ(r.gyr_rad_s[2], Eigen::Vector3d(0.5, 0, 0));
    EXPECT_TRUE(r.acc_m_s2[3].array().isNaN().all());
}

TEST_F(XsensFile, NonNumericFieldNamesLineAndColumn) {
    const std::string p = write("bad.txt", std::string(kOldHeader) + kColumns +
                                               "00010\t\t1\t2\t3\t4\t5\t6\n"
                                               "00011\t\t1\tabc\t3\t4\t5\t6\n");
    const Error e = expect_error([&] { read_xsens_text(p); });
    EXPECT_EQ(std::string(e.what()), p + ":7: column Acc_Y: cannot read 'abc' as a number");
}

TEST_F(XsensFile, BadPacketCounterIsAnError) {
    const std::string p = write("badc.txt", std::string(kOldHeader) + kColumns + "1x\t\t1\t2\t3\t4\t5\t6\n");
    const Error e = expect_error([&] { read_xsens_text(p); });
    EXPECT_EQ(e.where(), p + ":6");
    EXPECT_TRUE(contains(e.reason(), "PacketCounter")) << e.what();
    const std::string q = write("bigc.txt", std::string(kOldHeader) + kColumns + "70000\t\t1\t2\t3\t4\t5\t6\n");
    EXPECT_EQ(expect_error([&] { read_xsens_text(q); }).where(), q + ":6");
}

TEST_F(XsensFile, CrlfAndBom) {
    const std::string body = "\xEF\xBB\xBF// Start Time: Unknown\r\n// Update Rate: 50.0Hz\r\n"
                             "PacketCounter,Acc_X,Acc_Y,Acc_Z,Gyr_X,Gyr_Y,Gyr_Z,Mag_X\r\n"
                             "00007,1.5,-2.5,9.75,0.125,-0.25,0.5,3\r\n"
                             "00008,1.25,,9.5,0.0625,-0.5,1e-3,\r\n";
    const auto r = read_xsens_text(write("crlf_00B40C45.txt", body));
    ASSERT_EQ(r.size(), 2u);
    EXPECT_DOUBLE_EQ(r.rate_hz, 50.0);
    EXPECT_EQ(r.device_id, "00B40C45");
    EXPECT_EQ(r.counter, (std::vector<std::int64_t>{7, 8}));
    expect_vec(r.acc_m_s2[0], 1.5, -2.5, 9.75);
    expect_vec(r.gyr_rad_s[0], 0.125, -0.25, 0.5);
    EXPECT_TRUE(std::isnan(r.acc_m_s2[1].y()));
    expect_vec(r.gyr_rad_s[1], 0.0625, -0.5, 0.001);  // the CR did not stick to the last needed field
    EXPECT_EQ(r.line, (std::vector<std::size_t>{4, 5}));
}

TEST_F(XsensFile, NanInfAndBlankBecomeNaN) {
    const std::string p = write("nan.txt", std::string(kOldHeader) + kColumns +
                                               "00001\t\tNaN\tnan\tInf\t-inf\t\t+1.5\n");
    const auto r = read_xsens_text(p);
    ASSERT_EQ(r.size(), 1u);
    for (int k = 0; k < 3; ++k) EXPECT_TRUE(std::isnan(r.acc_m_s2[0][k])) << k;
    EXPECT_TRUE(std::isnan(r.gyr_rad_s[0].x()));
    EXPECT_TRUE(std::isnan(r.gyr_rad_s[0].y()));
    EXPECT_DOUBLE_EQ(r.gyr_rad_s[0].z(), 1.5);
}

TEST_F(XsensFile, ColumnsFoundByNameNotPosition) {
    const std::string p = write("order.txt", std::string(kOldHeader) +
                                                 "Gyr_Z;Quat_q0;Acc_Z;Gyr_Y;Acc_Y;PacketCounter;Gyr_X;Acc_X\n"
                                                 "6;0.5;3;5;2;00100;4;1\n");
    const auto r = read_xsens_text(p);
    ASSERT_EQ(r.size(), 1u);
    EXPECT_EQ(r.counter.front(), 100);
    expect_vec(r.acc_m_s2[0], 1, 2, 3);
    expect_vec(r.gyr_rad_s[0], 4, 5, 6);
}

TEST_F(XsensFile, DecimalCommaInSemicolonFile) {
    const std::string p = write("dc.txt", std::string(kOldHeader) +
                                              "PacketCounter;Acc_X;Acc_Y;Acc_Z;Gyr_X;Gyr_Y;Gyr_Z\n"
                                              "00001;9,81;-0,5;0;0,001;2;-3,25\n");
    const auto r = read_xsens_text(p);
    expect_vec(r.acc_m_s2[0], 9.81, -0.5, 0.0);
    expect_vec(r.gyr_rad_s[0], 0.001, 2.0, -3.25);
}

TEST_F(XsensFile, ShortRows) {
    // Missing trailing fields that are only other columns are fine...
    const std::string ok = write("ok.txt", std::string(kOldHeader) +
                                               "PacketCounter\tAcc_X\tAcc_Y\tAcc_Z\tGyr_X\tGyr_Y\tGyr_Z\tMag_X\tMag_Y\n"
                                               "00001\t1\t2\t3\t4\t5\t6\n");
    EXPECT_EQ(read_xsens_text(ok).size(), 1u);
    // ...but a row that ends before a needed column is an error naming the line.
    const std::string bad = write("short.txt", std::string(kOldHeader) + kColumns +
                                                   "00001\t\t1\t2\t3\t4\t5\t6\n"
                                                   "00002\t\t1\t2\t3\t4\n");
    const Error e = expect_error([&] { read_xsens_text(bad); });
    EXPECT_EQ(e.where(), bad + ":7");
    EXPECT_TRUE(contains(e.reason(), "Gyr_Y")) << e.what();
}

TEST_F(XsensFile, NoCounterColumnCountsRows) {
    const std::string p = write("nocount.txt", std::string(kOldHeader) +
                                                   "Acc_X Acc_Y Acc_Z Gyr_X Gyr_Y Gyr_Z\n1 2 3 4 5 6\n1 2 3 4 5 6\n"
                                                   "1 2 3 4 5 6\n");
    const auto r = read_xsens_text(p);
    EXPECT_EQ(r.counter, (std::vector<std::int64_t>{0, 1, 2}));
}

TEST_F(XsensFile, RateFromSampleTimeFine) {
    // New header, no Update Rate: 50 Hz = 200 ticks, crossing the uint32 wrap, with one lost packet
    // (counter 3 -> 5, 400 ticks) and one blank SampleTimeFine.
    const std::string p = write("stf.txt", "// General information: \n//  DeviceId: 00B4ABCD\n"
                                           "PacketCounter,SampleTimeFine,Acc_X,Acc_Y,Acc_Z,Gyr_X,Gyr_Y,Gyr_Z\n"
                                           "00001,4294967000,1,2,3,4,5,6\n"
                                           "00002,4294967200,1,2,3,4,5,6\n"
                                           "00003,104,1,2,3,4,5,6\n"
                                           "00005,504,1,2,3,4,5,6\n"
                                           "00006,,1,2,3,4,5,6\n"
                                           "00007,904,1,2,3,4,5,6\n");
    const auto r = read_xsens_text(p);
    EXPECT_NEAR(r.rate_hz, 50.0, 1e-9);
    EXPECT_EQ(r.device_id, "00B4ABCD");
    XsensReadOptions opt;
    opt.rate_hz = 100.0;
    const Error e = expect_error([&] { read_xsens_text(p, opt); });
    EXPECT_TRUE(contains(e.reason(), "50 Hz") && contains(e.reason(), "100 Hz")) << e.what();
}

TEST_F(XsensFile, UpdateRateContradictingSampleTimeFineIsAnError) {
    // A header saying 60 Hz on rows 100 ticks apart (100 Hz) had been believed: a time axis 1.67x too
    // long, a calibration "good" on it. Clock drift (100.5 Hz) and a lost packet still pass.
    auto file = [&](const char* name, const char* rate, double ticks_per_packet) {
        std::string t = std::string("// Update Rate: ") + rate + "\n" + kColumns;
        for (int i = 0; i < 300; ++i) {
            if (i == 150) continue;  // one lost packet
            t += fmt::format("{}\t{}\t9.81\t0.5\t-0.25\t0.125\t-1.5\t2\n", 1000 + i,
                             static_cast<long long>(std::llround(5000 + i * ticks_per_packet)));
        }
        return write(name, t);
    };
    const std::string bad = file("h60.txt", "60.0Hz", 100.0);
    const Error e = expect_error([&] { read_xsens_text(bad); });
    EXPECT_EQ(e.where(), bad + ":1");
    EXPECT_TRUE(contains(e.reason(), "states 60 Hz but the SampleTimeFine column advances at 100 Hz")) << e.what();
    EXPECT_NEAR(read_xsens_text(file("h100.txt", "100.0Hz", 100.0)).rate_hz, 100.0, 1e-12);
    EXPECT_NEAR(read_xsens_text(file("drift.txt", "100.0Hz", 1e4 / 100.5)).rate_hz, 100.0, 1e-12);  // the header's
}

// Every other SampleTimeFine blank, as plain rows otherwise (the one-pass row scan reads them): a
// blank is no time stamp, so the rate comes from the stamped rows alone (100 ticks per packet).
TEST_F(XsensFile, BlankSampleTimeFineIsNoTimeStamp) {
    std::string text = "PacketCounter\tSampleTimeFine\tAcc_X\tAcc_Y\tAcc_Z\tGyr_X\tGyr_Y\tGyr_Z\n";
    for (int i = 1; i <= 41; ++i)
        text += fmt::format("{:05d}\t{}\t9.81\t0.5\t-0.25\t0.125\t-1.5\t2\n", i, i % 2 ? std::to_string(i * 100) : "");
    const auto r = read_xsens_text(write("blank_stf.txt", text));
    EXPECT_NEAR(r.rate_hz, 100.0, 1e-9);
    ASSERT_EQ(r.size(), 41u);
    expect_vec(r.acc_m_s2[1], 9.81, 0.5, -0.25);
    expect_vec(r.gyr_rad_s[40], 0.125, -1.5, 2.0);
}

TEST_F(XsensFile, RateOutOfRange) {
    const std::string zero = write("zero.txt", std::string("// Update Rate: 0.0Hz\n") + kColumns +
                                                   "00001\t\t1\t2\t3\t4\t5\t6\n");
    EXPECT_TRUE(contains(expect_error([&] { read_xsens_text(zero); }).reason(), "outside"));
    const std::string big = write("big.txt", std::string("// Update Rate: 20000Hz\n") + kColumns +
                                                 "00001\t\t1\t2\t3\t4\t5\t6\n");
    EXPECT_TRUE(contains(expect_error([&] { read_xsens_text(big); }).reason(), "outside"));
    const std::string none = write("none.txt", std::string("// General information:\n") + kColumns +
                                                   "00001\t\t1\t2\t3\t4\t5\t6\n");
    XsensReadOptions opt;
    opt.rate_hz = -5;
    EXPECT_TRUE(contains(expect_error([&] { read_xsens_text(none, opt); }).reason(), "--rate"));
}

TEST_F(XsensFile, MissingColumns) {
    const std::string noacc = write("noacc.txt", std::string(kOldHeader) +
                                                     "PacketCounter\tGyr_X\tGyr_Y\tGyr_Z\n00001\t1\t2\t3\n");
    const Error e = expect_error([&] { read_xsens_text(noacc); });
    EXPECT_EQ(e.where(), noacc);
    EXPECT_TRUE(contains(e.reason(), "no accelerometer columns (Acc_X, Acc_Y, Acc_Z)")) << e.what();
    const std::string nogz = write("nogz.txt", std::string(kOldHeader) +
                                                   "PacketCounter\tAcc_X\tAcc_Y\tAcc_Z\tGyr_X\tGyr_Y\n00001\t1\t2\t3\t4\t5\n");
    EXPECT_TRUE(contains(expect_error([&] { read_xsens_text(nogz); }).reason(), "Gyr_Z"));
}

TEST_F(XsensFile, UnreadableFiles) {
    const std::string missing = (dir / "absent.txt").string();
    Error e = expect_error([&] { read_xsens_text(missing); });
    EXPECT_EQ(e.where(), missing);
    EXPECT_EQ(e.reason(), "no such file");

    e = expect_error([&] { read_xsens_text(dir.string()); });
    EXPECT_EQ(e.where(), dir.string());
    EXPECT_TRUE(contains(e.reason(), "directory"));

    const std::string empty = write("empty.txt", "");
    e = expect_error([&] { read_xsens_text(empty); });
    EXPECT_EQ(e.where(), empty);
    EXPECT_EQ(e.reason(), "empty file");

    const std::string comments = write("comments.txt", kOldHeader);
    e = expect_error([&] { read_xsens_text(comments); });
    EXPECT_EQ(e.where(), comments);
    EXPECT_TRUE(contains(e.reason(), "no header line"));

    const std::string header_only = write("header.txt", std::string(kOldHeader) + kColumns + "\n");
    e = expect_error([&] { read_xsens_text(header_only); });
    EXPECT_EQ(e.where(), header_only);
    EXPECT_TRUE(contains(e.reason(), "no data rows"));

    const std::string csv = write("other.csv", "time,x,y\n0,1,2\n");
    e = expect_error([&] { read_xsens_text(csv); });
    EXPECT_EQ(e.where(), csv + ":1");
    EXPECT_TRUE(contains(e.reason(), "not an Xsens column header"));
}

TEST_F(XsensFile, WriteReadRoundTrip) {
    ImuRecording rec;
    rec.rate_hz = 100.0;
    rec.device_id = "00B40C45";
    std::mt19937 rng(7);
    std::normal_distribution<double> nd(0.0, 3.0);
    for (int i = 0; i < 50; ++i) {
        if (i == 20) continue;  // a lost packet
        rec.counter.push_back(65500 + i);  // wraps at 65536
        // Magnitudes from 1e-3 to ~1e3, all within the sensor ranges the reader accepts
        // (kMaxAbsAcc_m_s2, kMaxAbsGyr_rad_s; beyond them a value is a bad value by design).
        rec.acc_m_s2.emplace_back(nd(rng) * 100, nd(rng), 9.81 + nd(rng));
        rec.gyr_rad_s.emplace_back(nd(rng) * 1e-3, nd(rng), nd(rng) * 10);
    }
    rec.acc_m_s2[5].y() = std::numeric_limits<double>::quiet_NaN();
    const std::string p = (dir / "rt_00B40C45.txt").string();
    kneeimu::write_xsens_text(p, rec);

    // MT Manager 4.x layout
    std::ifstream in(p);
    std::string l1, l2, l3, l4, l5, l6;
    std::getline(in, l1), std::getline(in, l2), std::getline(in, l3), std::getline(in, l4);
    std::getline(in, l5), std::getline(in, l6);
    EXPECT_EQ(l1, "// Start Time: Unknown");
    EXPECT_EQ(l2, "// Update Rate: 100.0Hz");
    EXPECT_EQ(l5, "PacketCounter\tSampleTimeFine\tAcc_X\tAcc_Y\tAcc_Z\tGyr_X\tGyr_Y\tGyr_Z");
    EXPECT_EQ(l6.substr(0, 6), "65500\t");

    const auto r = read_xsens_text(p);
    ASSERT_EQ(r.size(), rec.size());
    EXPECT_DOUBLE_EQ(r.rate_hz, 100.0);
    EXPECT_EQ(r.device_id, "00B40C45");
    EXPECT_EQ(r.counter, rec.counter);
    for (std::size_t i = 0; i < r.size(); ++i) {
        for (int k = 0; k < 3; ++k) {
            const double a = rec.acc_m_s2[i][k], g = rec.gyr_rad_s[i][k];
            if (std::isnan(a))
                EXPECT_TRUE(std::isnan(r.acc_m_s2[i][k]));
            else
                EXPECT_NEAR(r.acc_m_s2[i][k], a, 1e-6 * std::max(1.0, std::abs(a)));
            EXPECT_NEAR(r.gyr_rad_s[i][k], g, 1e-6 * std::max(1.0, std::abs(g)));
        }
    }
    // No temporary file left beside the output
    int files = 0;
    for (const auto& e : fs::directory_iterator(dir)) files += e.is_regular_file() ? 1 : 0;
    EXPECT_EQ(files, 1);
}

// The writer (the simulator's) writes only rates the readers read (readable_rate): 0.5 Hz had been
// written, a file every reader then refused; 1 Hz and 10 kHz are the bounds and write.
TEST_F(XsensFile, WriterRefusesARateTheReadersRefuse) {
    ImuRecording rec;
    for (int i = 0; i < 3; ++i) {
        rec.counter.push_back(i);
        rec.acc_m_s2.emplace_back(0.0, 0.0, 9.81);
        rec.gyr_rad_s.emplace_back(0.0, 0.1, 0.0);
    }
    for (const double rate : {0.5, 0.0, -1.0, 10000.5, std::numeric_limits<double>::quiet_NaN()}) {
        rec.rate_hz = rate;
        const std::string p = (dir / fmt::format("r{}.txt", rate)).string();
        const Error e = expect_error([&] { kneeimu::write_xsens_text(p, rec); });
        EXPECT_EQ(e.where(), p);
        EXPECT_TRUE(contains(e.reason(), "is outside [1, 10000] Hz")) << rate << ": " << e.what();
        EXPECT_FALSE(fs::exists(p)) << rate;
    }
    for (const double rate : {1.0, 10000.0}) {
        rec.rate_hz = rate;
        const std::string p = (dir / fmt::format("ok{}.txt", rate)).string();
        kneeimu::write_xsens_text(p, rec);
        EXPECT_EQ(read_xsens_text(p).rate_hz, rate);
    }
}

// The streaming reader's 1 MiB blocks: a 3.6 MB file (lines cross every block boundary; CRLF ends,
// so a block may end between CR and LF) reads back every row, counter and line number; without an
// Update Rate line the rate comes from the first 65536 rows' SampleTimeFine (the file has 70000).
TEST_F(XsensFile, LargeFileAcrossReadBlocks) {
    constexpr int n = 70000;
    std::string text = "PacketCounter\tSampleTimeFine\tAcc_X\tAcc_Y\tAcc_Z\tGyr_X\tGyr_Y\tGyr_Z\r\n";
    for (int i = 0; i < n; ++i)
        text += std::to_string(i % 65536) + "\t" + std::to_string(1000 + 100 * i) + "\t" + std::to_string(0.001 * i) +
                "\t-9.81\t0.25\t" + std::to_string(i) + "e-6\t0\t0." + std::string(i % 7, '1') + "0\r\n";
    // (Gyr_Z 0.0 .. 0.1111110: lines of varying length, within the gyroscope range the reader
    // accepts; 1111110 rad/s would be a bad value, kMaxAbsGyr_rad_s.)
    ASSERT_GT(text.size(), std::size_t{3} << 20);
    const std::string p = write("large.txt", text);
    const auto r = read_xsens_text(p);
    ASSERT_EQ(r.size(), static_cast<std::size_t>(n));
    EXPECT_DOUBLE_EQ(r.rate_hz, 100.0);
    for (int i = 0; i < n; ++i) {
        const auto k = static_cast<std::size_t>(i);
        ASSERT_EQ(r.counter[k], i) << i;  // unwrapped across 65535 -> 0
        ASSERT_EQ(r.line[k], k + 2) << i;
        ASSERT_NEAR(r.acc_m_s2[k].x(), 0.001 * i, 1e-9) << i;
        ASSERT_EQ(r.gyr_rad_s[k].x(), std::stod(std::to_string(i) + "e-6")) << i;
        ASSERT_EQ(r.gyr_rad_s[k].z(), std::stod("0." + std::string(i % 7, '1') + "0")) << i;
    }
    // The row source gives the same rows one by one.
    XsensTextReader rows(p);
    ImuRow row;
    std::size_t k = 0;
    while (rows.next(row)) {
        ASSERT_LT(k, r.size());
        ASSERT_EQ(row.counter, r.counter[k]);
        ASSERT_EQ(row.line, r.line[k]);
        ++k;
    }
    EXPECT_EQ(k, r.size());
    // A single line longer than the block is an error naming the line, not a crash or a hang.
    const std::string big = write("one_line.txt", std::string(3u << 20, 'x'));
    const Error e = expect_error([&] { read_xsens_text(big); });
    EXPECT_NE(std::string(e.what()).find("one_line.txt:1"), std::string::npos) << e.what();
}

TEST_F(XsensFile, WriteNonIntegerRateReadsBackTheRate) {
    ImuRecording rec;
    rec.rate_hz = 1000.0 / 3.0;
    for (int i = 0; i < 5; ++i) {
        rec.counter.push_back(i);
        rec.acc_m_s2.emplace_back(1, 2, 3);
        rec.gyr_rad_s.emplace_back(4, 5, 6);
    }
    const std::string p = (dir / "r.txt").string();
    kneeimu::write_xsens_text(p, rec);
    EXPECT_NEAR(read_xsens_text(p).rate_hz, rec.rate_hz, 1e-9);

    rec.rate_hz = 0.0;
    EXPECT_EQ(expect_error([&] { kneeimu::write_xsens_text(p, rec); }).where(), p);
}

// Issue 18.13: values no sensor can give (1e308, 1e6 m/s^2, 1e4 rad/s) are bad values (NaN, for
// the align stage to repair and flag), in the whole-file and the streaming reader alike; values
// inside the widest sensor ranges are kept as they are.
TEST_F(XsensFile, PhysicallyImpossibleValuesAreBadValues) {
    const std::string p = write("huge.txt", std::string(kOldHeader) + kColumns +
                                                "00000\t0\t1e308\t0\t9.81\t0\t0\t0\n"
                                                "00001\t100\t0\t1e6\t9.81\t0\t0\t0\n"
                                                "00002\t200\t0\t0\t9.81\t1e4\t0\t-1e308\n"
                                                "00003\t300\t-1999\t0\t9.81\t99\t-99\t0\n");
    const ImuRecording r = read_xsens_text(p);
    ASSERT_EQ(r.size(), 4u);
    EXPECT_TRUE(std::isnan(r.acc_m_s2[0].x()));
    EXPECT_TRUE(std::isnan(r.acc_m_s2[1].y()));
    EXPECT_TRUE(std::isnan(r.gyr_rad_s[2].x()));
    EXPECT_TRUE(std::isnan(r.gyr_rad_s[2].z()));
    EXPECT_DOUBLE_EQ(r.acc_m_s2[0].z(), 9.81);  // the other components stay
    expect_vec(r.acc_m_s2[3], -1999, 0, 9.81);
    expect_vec(r.gyr_rad_s[3], 99, -99, 0);
    XsensTextReader rows(p);
    ImuRow row;
    ASSERT_TRUE(rows.next(row));
    EXPECT_TRUE(std::isnan(row.acc_m_s2.x()));
    // read_imu (every format goes through the same bound)
    const ImuRecording g = kneeimu::read_imu(p);
    EXPECT_TRUE(std::isnan(g.gyr_rad_s[2].x()));
}

// Issue 18.14: CR-only line ends (old Mac format) read as lines, not "no header line".
TEST_F(XsensFile, CrOnlyLineEndsReadLikeLf) {
    std::string text = std::string(kOldHeader) + kColumns;
    for (int i = 0; i < 50; ++i) text += fmt::format("{:05d}\t{}\t0.1\t0.2\t9.8\t0.01\t0.02\t{}\n", i, i * 100, i);
    std::string cr = text;
    std::replace(cr.begin(), cr.end(), '\n', '\r');
    const ImuRecording a = read_xsens_text(write("lf.txt", text));
    const ImuRecording b = read_xsens_text(write("cr.txt", cr));
    ASSERT_EQ(a.size(), 50u);
    ASSERT_EQ(b.size(), a.size());
    for (std::size_t i = 0; i < a.size(); ++i) {
        EXPECT_EQ(b.counter[i], a.counter[i]);
        EXPECT_EQ(b.line[i], a.line[i]);
        EXPECT_EQ(b.gyr_rad_s[i], a.gyr_rad_s[i]);
    }
    EXPECT_EQ(kneeimu::detect_format(write("cr2.txt", cr)), kneeimu::ImuFormat::xsens_text);
}

// Issue 18.8: the streaming reader on a FIFO: the rate prescan reads ahead and goes back, so the
// pipe's bytes are kept, read once, and the rows equal the regular file's.
TEST_F(XsensFile, StreamingReaderOnAFifoReadsEveryRowOnce) {
    std::string text = "// Start Time: Unknown\n" + std::string(kColumns);  // rate from SampleTimeFine: prescan
    for (int i = 0; i < 3000; ++i)
        text += fmt::format("{:05d}\t{}\t0.1\t0.2\t9.8\t0.01\t0.02\t{}\n", i, i * 100, i * 0.01);
    const std::string reg = write("reg.txt", text);
    const std::string fifo = (dir / "pipe_00B421AF.txt").string();
    ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
    std::thread writer([&] {
        std::ofstream out(fifo, std::ios::binary);
        out << text;
    });
    ImuRecording r;
    try {
        r = read_xsens_text(fifo);
    } catch (...) {
        writer.join();
        throw;
    }
    writer.join();
    const ImuRecording want = read_xsens_text(reg);
    EXPECT_DOUBLE_EQ(r.rate_hz, 100.0);
    EXPECT_EQ(r.device_id, "00B421AF");
    ASSERT_EQ(r.size(), want.size());
    for (std::size_t i = 0; i < r.size(); ++i) ASSERT_EQ(r.gyr_rad_s[i], want.gyr_rad_s[i]) << i;
}
