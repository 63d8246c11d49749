// Bad input (issue 8): the command line on every file of tests/bad_input/ (malformed, truncated,
// mislabelled, absurd; listed with their role in tests/bad_input/cases.txt) and on a few cases
// generated here (a directory given as a file, 10^7 identical rows, outputs that name an input).
//
// Every run must end with exit 1 and exactly one line on stderr naming the file and a reason; it
// must not crash (a signal, exit 2 "internal error", a sanitizer report), hang (each run has a
// `timeout`), modify its input, or leave an output or a temporary file behind.
#include <gtest/gtest.h>

#include "support/command.hpp"
#include "support/temp_dir.hpp"

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <vector>

namespace fs = std::filesystem;

namespace {

const fs::path kCorpus = fs::path(__FILE__).parent_path() / "bad_input";

using kneeimu::test::slurp;

std::string q(const std::string& s) { return "'" + s + "'"; }

using CliRun = kneeimu::test::CommandResult;

/// Runs `kneeimu ARGS` with a timeout, stdout and stderr captured separately.
CliRun cli(const std::string& args, const fs::path& /*scratch*/, int timeout_s = 20) {
    // ASan's default exit code is 1, the same as a user error: make a sanitizer report unmistakable.
    setenv("ASAN_OPTIONS", "exitcode=86:detect_leaks=1", 0);
    setenv("UBSAN_OPTIONS", "halt_on_error=1:print_stacktrace=1", 0);
    return kneeimu::test::run_cli_split(args, {.stdin_data = {}, .timeout_s = static_cast<double>(timeout_s)});
}

std::vector<std::string> listing(const fs::path& dir) {
    std::vector<std::string> v;
    for (const auto& e : fs::recursive_directory_iterator(dir)) v.push_back(e.path().lexically_relative(dir).string());
    std::sort(v.begin(), v.end());
    return v;
}

/// The checks of one run that must fail: exit 1, one stderr line naming `names`, no output left.
void expect_one_line_error(const CliRun& r, const std::string& names, const fs::path& outdir, const std::string& what) {
    SCOPED_TRACE(what);
    EXPECT_EQ(r.status, 1) << "stderr: " << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << "stderr: " << r.err;
    EXPECT_EQ(r.err.rfind("kneeimu: error: ", 0), 0u) << "stderr: " << r.err;
    // `names`: what the line must contain; "A|B": one of them (a calibration refused for the data
    // names the thigh file, the first of the pair, even when the shank file is the odd one).
    bool named = names.empty();
    std::stringstream ns(names);
    for (std::string n; std::getline(ns, n, '|');) named = named || r.err.find(n) != std::string::npos;
    EXPECT_TRUE(named) << "stderr does not name " << names << ": " << r.err;
    EXPECT_TRUE(listing(outdir).empty()) << "left behind in the output folder: " << listing(outdir).front();
}

/// The checks of every run: no crash, no hang, no sanitizer report, and at most one error line.
void expect_no_crash(const CliRun& r, const std::string& what) {
    SCOPED_TRACE(what);
    EXPECT_TRUE(r.status == 0 || r.status == 1) << "exit " << r.status << " (-2: timeout, 2: internal "
                                                      << "error, 86: sanitizer, >= 128: signal); stderr: " << r.err;
    EXPECT_EQ(r.err.find("Sanitizer"), std::string::npos) << r.err;
    EXPECT_EQ(r.err.find("runtime error"), std::string::npos) << r.err;
    if (r.status != 0)
        EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << "stderr: " << r.err;
}

struct Case {
    std::string file, role;
    std::set<std::string> must_fail;
};

std::vector<Case> cases() {
    std::vector<Case> v;
    std::ifstream f(kCorpus / "cases.txt");
    std::string line;
    while (std::getline(f, line)) {
        if (line.empty() || line[0] == '#') continue;
        std::istringstream is(line);
        Case c;
        std::string mf;
        is >> c.file >> c.role >> mf;
        std::stringstream ms(mf);
        for (std::string x; std::getline(ms, x, ',');)
            if (x != "-") c.must_fail.insert(x);
        v.push_back(c);
    }
    return v;
}

class BadInput : public ::testing::Test {
protected:
    void SetUp() override {
        tmp = std::make_unique<kneeimu::test::TempDir>("bad");
        dir = tmp->dir;
        fs::create_directories(dir / "good");
        fs::create_directories(dir / "out");
        corpus_before = listing(kCorpus);
    }
    void TearDown() override {
        EXPECT_EQ(listing(kCorpus), corpus_before) << "files appeared in or vanished from " << kCorpus;
        tmp.reset();
    }
    std::unique_ptr<kneeimu::test::TempDir> tmp;
    /// A good simulated pair (15 s calibration motion, 100 Hz) and a hand-written calibration.
    void make_good() {
        const CliRun r = cli("simulate --motion calibration --duration 15 -o " + q((dir / "good" / "cal").string()), dir);
        ASSERT_EQ(r.status, 0) << r.err;
        std::ofstream(dir / "good" / "c.json")
            << R"({"format": "kneeimu-calibration", "version": 1, "j_thigh": [0, 0, -1], "j_shank": [0, 0, -1],
                  "o_thigh_m": [0.2, 0, 0], "o_shank_m": [-0.1, 0, 0], "rate_hz": 100.0, "zero_offset_deg": 0.0})";
        thigh = (dir / "good" / "cal_thigh.txt").string();
        shank = (dir / "good" / "cal_shank.txt").string();
        cal = (dir / "good" / "c.json").string();
    }
    /// Runs `args`; checks no crash; if `must_fail`, the one-line error naming `names`; always that
    /// the inputs are unchanged and, after a failure, that nothing was written to out/.
    void check(const std::string& args, bool must_fail, const std::string& names, const std::vector<fs::path>& inputs,
               const std::string& what, int timeout_s = 20) {
        std::vector<std::string> before;
        for (const auto& i : inputs) before.push_back(fs::is_regular_file(i) ? slurp(i) : "");
        const CliRun r = cli(args, dir, timeout_s);
        expect_no_crash(r, what);
        if (must_fail) expect_one_line_error(r, names, dir / "out", what);
        else if (r.status != 0) expect_one_line_error(r, "", dir / "out", what);
        for (std::size_t k = 0; k < inputs.size(); ++k)
            if (fs::is_regular_file(inputs[k]))
                EXPECT_TRUE(slurp(inputs[k]) == before[k]) << what << ": input " << inputs[k] << " was modified";
        for (const auto& e : fs::directory_iterator(dir / "out")) fs::remove_all(e.path());
        ++runs;
    }
    fs::path dir;
    std::vector<std::string> corpus_before;
    std::string thigh, shank, cal;
    int runs = 0;
};

TEST_F(BadInput, CorpusHasAtLeastFortyFilesAllListed) {
    std::set<std::string> listed;
    for (const auto& c : cases()) listed.insert(c.file);
    std::size_t n = 0;
    for (const auto& e : fs::directory_iterator(kCorpus)) {
        const std::string name = e.path().filename().string();
        if (name == "cases.txt" || name == "make_corpus.py" || name == "README.md") continue;
        ++n;
        EXPECT_TRUE(listed.count(name)) << name << " is not in cases.txt";
    }
    for (const auto& f : listed) EXPECT_TRUE(fs::exists(kCorpus / f)) << f << " is listed but missing";
    EXPECT_GE(n, 40u);
}


TEST_F(BadInput, DataFilesCalibrateAsThigh) {
    make_good();
    for (const auto& c : cases()) {
        if (c.role != "data") continue;
        const std::string f = (kCorpus / c.file).string();
        check("calibrate --thigh " + q(f) + " --shank " + q(shank) + " -o " + q((dir / "out" / "c.json").string()),
              c.must_fail.count("calibrate"), c.file, {f, shank}, "calibrate --thigh " + c.file);
    }
}

TEST_F(BadInput, DataFilesCalibrateAsShank) {
    make_good();
    for (const auto& c : cases()) {
        if (c.role != "data") continue;
        const std::string f = (kCorpus / c.file).string();
        check("calibrate --thigh " + q(thigh) + " --shank " + q(f) + " -o " + q((dir / "out" / "c.json").string()),
              c.must_fail.count("calibrate"), c.file + "|" + thigh, {f, thigh}, "calibrate --shank " + c.file);
    }
}

TEST_F(BadInput, DataFilesAngle) {
    make_good();
    for (const auto& c : cases()) {
        if (c.role != "data") continue;
        const std::string f = (kCorpus / c.file).string();
        const std::string out = q((dir / "out" / "a.csv").string());
        check("angle --calibration " + q(cal) + " --thigh " + q(f) + " --shank " + q(shank) + " -o " + out,
              c.must_fail.count("angle"), c.file, {f, shank, cal}, "angle --thigh " + c.file);
        check("angle --calibration " + q(cal) + " --thigh " + q(thigh) + " --shank " + q(f) + " -o " + out,
              c.must_fail.count("angle"), c.file, {f, thigh, cal}, "angle --shank " + c.file);
    }
}

// A trial at another rate than the calibration (a note is printed on success) whose shank file
// turns bad after the first chunk has been read: still exactly one stderr line, nothing written.
TEST_F(BadInput, BadRowLateInATrialAtAnotherRate) {
    make_good();
    const fs::path w = dir / "good" / "w50";
    const CliRun r = cli("simulate --motion walking --duration 400 --rate 50 -o " + q(w.string()), dir);
    ASSERT_EQ(r.status, 0) << r.err;
    const fs::path t = dir / "good" / "w50_thigh.txt", s = dir / "good" / "w50_shank.txt";
    std::string text = slurp(s);
    std::size_t pos = 0;
    for (int k = 0; k < 19000; ++k) pos = text.find('\n', pos) + 1;  // past the first 16384-sample chunk
    text.insert(pos, "not\ta\trow\n");
    std::ofstream(s, std::ios::binary) << text;
    const std::string out = q((dir / "out" / "a.csv").string());
    check("angle --calibration " + q(cal) + " --thigh " + q(t.string()) + " --shank " + q(s.string()) + " -o " + out,
          true, "w50_shank.txt:", {t, s, fs::path(cal)}, "angle, bad row at line 19001 of a 50 Hz shank");
}

TEST_F(BadInput, DataFilesInfo) {
    for (const auto& c : cases()) {
        if (c.role != "data") continue;
        const std::string f = (kCorpus / c.file).string();
        check("info " + q(f), c.must_fail.count("info"), c.file, {f}, "info " + c.file);
        check("info --json " + q(f), c.must_fail.count("info"), c.file, {f}, "info --json " + c.file);
    }
}

TEST_F(BadInput, CalibrationFiles) {
    make_good();
    for (const auto& c : cases()) {
        if (c.role != "calibration") continue;
        const std::string f = (kCorpus / c.file).string();
        check("angle --calibration " + q(f) + " --thigh " + q(thigh) + " --shank " + q(shank) + " -o " +
                  q((dir / "out" / "a.csv").string()),
              c.must_fail.count("angle"), c.file, {f, thigh, shank}, "angle --calibration " + c.file);
    }
}

TEST_F(BadInput, MappingFiles) {
    for (const auto& c : cases()) {
        if (c.role != "mapping") continue;
        const std::string f = (kCorpus / c.file).string();
        check("calibrate --mapping " + q(f) + " -o " + q((dir / "out" / "c.json").string()),
              c.must_fail.count("calibrate"), c.file, {f}, "calibrate --mapping " + c.file);
    }
}

// Control bytes a file puts into a message are shown escaped (\x00, \t, ...): a NUL had ended the
// message there ("cannot read '9.797"), an ESC or CR would act on the terminal. (A NUL in the
// first 4096 bytes makes the file binary: nul_bytes.txt; here the bad row comes later.)
TEST_F(BadInput, ControlBytesOfAFileAreShownEscapedInTheMessage) {
    auto export_with = [&](const std::string& name, const std::string& bad_field) {
        std::string t = "PacketCounter\tAcc_X\tAcc_Y\tAcc_Z\tGyr_X\tGyr_Y\tGyr_Z\n";
        for (int i = 1; i <= 400; ++i) t += std::to_string(i) + "\t9.81\t0\t0.3\t0\t0.1\t-0.2\n";
        t += "401\t" + bad_field + "\t0\t0.3\t0\t0.1\t-0.2\n";
        const fs::path f = dir / name;
        std::ofstream(f, std::ios::binary) << t;
        return f.string();
    };
    const std::string nul = export_with("nul_00B42D4B.txt", std::string("9.797\0\0\0\0" "74", 11));
    CliRun r = cli("info --rate 100 " + q(nul), dir);
    EXPECT_EQ(r.status, 1);
    EXPECT_EQ(r.err, "kneeimu: error: " + nul + ":402: column Acc_X: cannot read '9.797\\x00\\x00\\x00\\x0074' as a number\n");
    const std::string esc = export_with("esc_00B42D4B.txt", "9.8\x1b[2J\x7f\r!");
    r = cli("info --rate 100 " + q(esc), dir);
    EXPECT_EQ(r.status, 1);
    EXPECT_EQ(r.err, "kneeimu: error: " + esc + ":402: column Acc_X: cannot read '9.8\\x1b[2J\\x7f\\r!' as a number\n");
}

// The same for what `info` prints of a readable file: a header's device id or column name holding
// a terminal escape reaches the terminal escaped (it had been printed as it was).
TEST_F(BadInput, InfoShowsControlBytesOfAHeaderEscaped) {
    std::string t = "// DeviceId: 00B4\x1b[2J\nPacketCounter\tAcc_X\tAcc_Y\tAcc_Z\tGyr_X\tGyr_Y\tGyr_Z\tEvil\x1b[31m\n";
    for (int i = 1; i <= 50; ++i) t += std::to_string(i) + "\t9.81\t0\t0.3\t0\t0.1\t-0.2\t1\n";
    const fs::path f = dir / "esc_header.txt";
    std::ofstream(f, std::ios::binary) << t;
    const CliRun r = cli("info --rate 100 " + q(f.string()), dir);
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_EQ(r.out.find('\x1b'), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("device 00B4\\x1b[2J"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("channel: Evil\\x1b[31m"), std::string::npos) << r.out;
}

TEST_F(BadInput, DirectoryGivenAsFile) {
    make_good();
    fs::create_directories(dir / "a_dir.txt");
    const std::string d = (dir / "a_dir.txt").string(), out = q((dir / "out" / "x").string());
    check("calibrate --thigh " + q(d) + " --shank " + q(shank) + " -o " + out, true, "a_dir.txt", {}, "calibrate dir");
    check("angle --calibration " + q(cal) + " --thigh " + q(thigh) + " --shank " + q(d) + " -o " + out, true,
          "a_dir.txt", {}, "angle dir");
    check("angle --calibration " + q(d) + " --thigh " + q(thigh) + " --shank " + q(shank) + " -o " + out, true,
          "a_dir.txt", {}, "angle --calibration dir");
    check("info " + q(d), true, "a_dir.txt", {}, "info dir");
    check("calibrate --mapping " + q(d) + " -o " + out, true, "a_dir.txt", {}, "mapping dir");
    check("calibrate --thigh " + q((dir / "missing.txt").string()) + " --shank " + q(shank) + " -o " + out, true,
          "missing.txt", {}, "missing file");
}

// 10^7 identical rows (generated here, ~170 MB, not committed): refused at the first repeat of
// the counter, in bounded time.
TEST_F(BadInput, TenMillionIdenticalRows) {
    make_good();
    const fs::path big = dir / "identical_00B42D4B.txt";
    {
        std::ofstream f(big, std::ios::binary);
        f << "// Update Rate: 100.0Hz\nPacketCounter\tAcc_X\tAcc_Y\tAcc_Z\tGyr_X\tGyr_Y\tGyr_Z\n";
        std::string block;
        for (int i = 0; i < 10000; ++i) block += "1\t0\t0\t9.81\t0\t0\t0\n";
        for (int i = 0; i < 1000; ++i) f << block;
    }
    ASSERT_GT(fs::file_size(big), 160'000'000u);
    check("calibrate --thigh " + q(big.string()) + " --shank " + q(shank) + " -o " + q((dir / "out" / "c.json").string()),
          true, big.filename().string(), {}, "calibrate 10^7 rows", 120);
    check("info " + q(big.string()), true, big.filename().string(), {}, "info 10^7 rows", 120);
    fs::remove(big);
}

// --output never names an input (any subcommand); a refused or failed write leaves nothing.
TEST_F(BadInput, OutputNeverOverwritesAnInput) {
    make_good();
    // a recording of two Xsens files (PREFIX-000_<ID>.txt) and a mapping file for it
    fs::copy_file(thigh, dir / "good" / "rec-000_00B421AF.txt");
    fs::copy_file(shank, dir / "good" / "rec-000_00B42263.txt");
    const std::string rt = (dir / "good" / "rec-000_00B421AF.txt").string();
    const std::string prefix = (dir / "good" / "rec").string();
    const std::string map = (dir / "good" / "map.txt").string();
    std::ofstream(map) << "thigh=00B421AF\nshank=00B42263\nrecording=rec\n";
    const std::vector<fs::path> all = {thigh, shank, cal, rt, map};
    auto refused = [&](const std::string& args, const std::string& what) {
        check(args, true, "overwrite the input", all, what);
    };
    refused("calibrate --thigh " + q(thigh) + " --shank " + q(shank) + " -o " + q(thigh), "calibrate -o thigh");
    refused("calibrate --thigh " + q(thigh) + " --shank " + q(shank) + " -o " + q(shank), "calibrate -o shank");
    refused("calibrate --thigh " + q(thigh) + " --shank " + q(shank) + " -o " +
                q((dir / "good" / "." / "cal_shank.txt").string()), "calibrate -o shank, other spelling");
    refused("calibrate --recording " + q(prefix) + " --thigh-id 00B421AF --shank-id 00B42263 -o " + q(rt),
            "calibrate --recording -o the thigh file of the recording");
    refused("calibrate --mapping " + q(map) + " -o " + q(map), "calibrate -o the mapping file");
    refused("calibrate --mapping " + q(map) + " -o " + q(rt), "calibrate --mapping -o a file of the recording");
    refused("angle --calibration " + q(cal) + " --thigh " + q(thigh) + " --shank " + q(shank) + " -o " + q(cal),
            "angle -o calibration");
    refused("angle --calibration " + q(cal) + " --thigh " + q(thigh) + " --shank " + q(shank) + " -o " + q(shank),
            "angle -o shank");
    refused("angle --calibration " + q(cal) + " --recording " + q(prefix) +
                " --thigh-id 00B421AF --shank-id 00B42263 -o " + q(rt), "angle --recording -o a file of it");
    // a hard link and a symbolic link to an input are the input
    fs::create_hard_link(thigh, dir / "good" / "hard.txt");
    fs::create_symlink(shank, dir / "good" / "soft.txt");
    refused("calibrate --thigh " + q(thigh) + " --shank " + q(shank) + " -o " + q((dir / "good" / "hard.txt").string()),
            "calibrate -o a hard link to thigh");
    refused("calibrate --thigh " + q(thigh) + " --shank " + q(shank) + " -o " + q((dir / "good" / "soft.txt").string()),
            "calibrate -o a symlink to shank");
    // gait: angles.csv in, gait.json + strides out
    const std::string angles = (dir / "good" / "angles.csv").string();
    ASSERT_EQ(cli("angle --calibration " + q(cal) + " --thigh " + q(thigh) + " --shank " + q(shank) + " -o " + q(angles),
                  dir).status, 0);
    const std::vector<fs::path> with_angles = {thigh, shank, cal, angles};
    check("gait --angles " + q(angles) + " -o " + q(angles), true, "overwrite the input", with_angles, "gait -o angles");
    check("gait --angles " + q(angles) + " -o " + q((dir / "out" / "g.json").string()) + " --strides " + q(angles),
          true, "overwrite the input", with_angles, "gait --strides angles");
    // stream: -o (calibration written after --calibrate-seconds) may not name --calibration
    check("stream --calibration " + q(cal) + " --calibrate-seconds 5 -o " + q(cal), true, "", with_angles,
          "stream -o calibration");
    // outputs into a folder that does not exist, or onto a folder: an error, nothing left
    check("calibrate --thigh " + q(thigh) + " --shank " + q(shank) + " -o " +
              q((dir / "out" / "no" / "such" / "c.json").string()), true, "c.json", all, "calibrate -o missing folder");
    fs::create_directories(dir / "good" / "adir");
    check("angle --calibration " + q(cal) + " --thigh " + q(thigh) + " --shank " + q(shank) + " -o " +
              q((dir / "good" / "adir").string()), true, "adir", all, "angle -o a folder");
    EXPECT_TRUE(fs::is_empty(dir / "good" / "adir"));
    for (const auto& e : fs::directory_iterator(dir / "good"))
        EXPECT_EQ(e.path().filename().string().find(".tmp"), std::string::npos) << "temporary file left: " << e.path();
}

}  // namespace

// read_xsens_mtb was declared in read.hpp but not defined (found writing fuzz/fuzz_mtb.cpp).
#include "kneeimu/error.hpp"
#include "kneeimu/read.hpp"

TEST(ReadXsensMtb, IsDefinedAndRefusesBadFiles) {
    const fs::path seeds = fs::path(__FILE__).parent_path().parent_path() / "fuzz" / "seeds" / "fuzz_mtb";
    const auto recs = kneeimu::read_xsens_mtb((seeds / "valid_float32.mtb").string());
    ASSERT_EQ(recs.size(), 1u);
    EXPECT_EQ(recs[0].size(), 40u);
    EXPECT_NEAR(recs[0].rate_hz, 100.0, 1e-9);
    EXPECT_THROW(kneeimu::read_xsens_mtb((kCorpus / "mtb_truncated.mtb").string()), kneeimu::Error);
    EXPECT_THROW(kneeimu::read_xsens_mtb((kCorpus / "mtb_bad_checksum.mtb").string()), kneeimu::Error);
    EXPECT_THROW(kneeimu::read_xsens_mtb((kCorpus / "header_only.txt").string()), kneeimu::Error);
}
