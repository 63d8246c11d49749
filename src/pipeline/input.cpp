// Input resolution: which file (and device in it) is the thigh and which the shank, from --thigh/
// --shank, a multi-sensor recording with device ids, or a mapping file; then read -> align.
#include <cctype>
#include <exception>
#include <filesystem>
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include <fmt/format.h>

#include "kneeimu/error.hpp"
#include "kneeimu/output_files.hpp"
#include "kneeimu/pipeline.hpp"
#include "kneeimu/read.hpp"
#include "kneeimu/read_ahead.hpp"

namespace fs = std::filesystem;

namespace kneeimu {
namespace {

bool same_existing_file(const std::string& out, const std::string& in) {
    std::error_code ec;
    if (in.empty() || !fs::exists(in, ec)) return false;
    if (fs::weakly_canonical(in, ec) == fs::weakly_canonical(out, ec)) return true;
    return fs::exists(out, ec) && fs::equivalent(out, in, ec);  // a hard link
}

void check_against(const std::vector<std::string>& outputs, const std::vector<std::string>& inputs) {
    for (const auto& out : outputs) check_not_input(out, inputs);
}

std::string upper(std::string s) {
    for (auto& c : s) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
    return s;
}

/// Xsens PREFIX*_<8 hex>.txt files of one recording, by device id.
std::map<std::string, std::vector<std::string>> recording_files(const std::string& prefix) {
    const fs::path p(prefix);
    const fs::path dir = p.parent_path().empty() ? fs::path(".") : p.parent_path();
    const std::string stem = p.filename().string();
    std::map<std::string, std::vector<std::string>> by_id;
    std::error_code ec;
    for (const auto& e : fs::directory_iterator(dir, ec)) {
        const std::string name = e.path().filename().string();
        if (name.compare(0, stem.size(), stem) != 0) continue;
        const std::string id = device_id_from_file_name(name);  // the read stage's one rule
        if (!id.empty()) by_id[upper(id)].push_back(e.path().string());
    }
    if (ec) throw Error(dir.string(), "cannot list the directory of --recording: " + ec.message());
    return by_id;
}

ReadOptions read_options(const TrialInput& in, const std::string& device) {
    ReadOptions ro = in.read;
    ro.device = device;
    return ro;
}

}  // namespace

void check_not_input(const std::string& out, const std::vector<std::string>& inputs) {
    for (const auto& in : inputs)
        if (same_existing_file(out, in)) throw Error(out, "the output would overwrite the input file " + in);
}

void check_outputs(const std::vector<std::string>& outputs, const std::vector<std::string>& inputs) {
    std::vector<std::string> given;
    for (const auto& o : outputs)
        if (!o.empty()) given.push_back(o);
    detail::check_distinct_outputs(given);
    for (const auto& o : given) {
        check_not_input(o, inputs);
        detail::check_replaceable(o);
    }
}

SensorPair resolve_inputs(const TrialInput& in, const std::vector<std::string>& outputs) {
    const bool files = !in.thigh_path.empty() || !in.shank_path.empty();
    const bool rec = !in.recording.empty() || !in.mapping_path.empty();
    // Options missing or not going together are command-line errors (exit 2); what the files named
    // hold, or a mapping file says, is the data's (exit 1).
    if (files && rec) throw UsageError("", "give either --thigh/--shank or --recording/--mapping, not both");
    if (!files && !rec)
        throw UsageError("", "no input: give --thigh FILE --shank FILE, or --recording PREFIX --thigh-id ID --shank-id ID, "
                        "or --mapping FILE");
    if (files) {
        check_against(outputs, {in.thigh_path, in.shank_path});
        if (in.thigh_path.empty() || in.shank_path.empty())
            throw UsageError("", fmt::format("--{} is missing: give both --thigh and --shank",
                                             in.thigh_path.empty() ? "thigh" : "shank"));
        return {{in.thigh_path, in.thigh_id}, {in.shank_path, in.shank_id}};
    }
    std::string recording = in.recording, thigh_id = in.thigh_id, shank_id = in.shank_id;
    const std::string where = in.mapping_path.empty() ? "--recording" : in.mapping_path;  // errors name the mapping
    check_against(outputs, {in.mapping_path, in.recording});
    if (!in.mapping_path.empty()) {
        if (!thigh_id.empty() || !shank_id.empty())
            throw UsageError(in.mapping_path,
                             "give the device ids either in the mapping file or with --thigh-id/--shank-id, not both");
        const DeviceMapping m = read_device_mapping(in.mapping_path);
        thigh_id = m.thigh;
        shank_id = m.shank;
        if (!m.recording.empty()) {
            if (!recording.empty() && recording != m.recording)
                throw Error(in.mapping_path, fmt::format("the mapping file names recording {} but --recording gives {}",
                                                         m.recording, recording));
            recording = m.recording;
        }
        if (recording.empty())
            throw Error(in.mapping_path, "no recording: add recording=PREFIX to the mapping file or give --recording");
    }
    const bool ids_given = in.mapping_path.empty();  // on the command line, not in the mapping file
    if (thigh_id.empty() || shank_id.empty()) {
        const std::string why = fmt::format("--{}-id is missing: name the thigh and the shank device",
                                            thigh_id.empty() ? "thigh" : "shank");
        if (ids_given) throw UsageError(where, why);
        throw Error(where, why);
    }
    if (upper(thigh_id) == upper(shank_id)) {
        const std::string why = fmt::format("thigh and shank are the same device {}", thigh_id);
        if (ids_given) throw UsageError(where, why);
        throw Error(where, why);
    }
    check_against(outputs, {recording});
    // One multi-device file (.mtb, APDM .csv/.h5): pick the devices inside it.
    if (fs::is_regular_file(recording)) return {{recording, thigh_id}, {recording, shank_id}};
    const auto by_id = recording_files(recording);
    std::string found;
    for (const auto& [id, f] : by_id) found += (found.empty() ? "" : ", ") + id;
    if (by_id.empty())
        throw Error(recording, "no files PREFIX*_<DeviceID>.txt of this recording (an Xsens multi-sensor export "
                               "names each sensor's file PREFIX-000_<DeviceID>.txt)");
    auto file_of = [&](const std::string& id, const char* seg) {
        auto it = by_id.find(upper(id));
        if (it == by_id.end())
            throw Error(recording, fmt::format("no {} device {} in this recording; device ids found: {}", seg, id, found));
        if (it->second.size() > 1)
            throw Error(recording, fmt::format("device {} has {} files ({}, ...): give a longer PREFIX", id,
                                               it->second.size(), it->second.front()));
        return it->second.front();
    };
    const std::string thigh_file = file_of(thigh_id, "thigh"), shank_file = file_of(shank_id, "shank");
    check_against(outputs, {thigh_file, shank_file});
    return {{thigh_file, ""}, {shank_file, ""}};
}

namespace {

// A file this small is read faster on one thread than a thread (and its memory arena) is set up
// (measured: 60 s calibration recordings, 0.5 MB each, took 9% more CPU on two threads).
constexpr std::uintmax_t kThreadedReadBytes = std::uintmax_t{4} << 20;

// HDF5 (the serial library Debian ships) is read on the main thread only: it is not thread-safe.
// Pipes and FIFOs too (their first bytes are awaited once, by the reader).
bool readable_on_a_thread(const std::string& path) {
    std::error_code ec;
    if (!fs::is_regular_file(path, ec) || fs::file_size(path, ec) < kThreadedReadBytes || ec) return false;
    try {
        return detect_format(path) != ImuFormat::apdm_h5;
    } catch (const Error&) {
        return false;  // the reader, on this thread, reports it
    }
}

// The thigh's and the shank's file read at once, the shank's on a second thread. The errors are
// those of reading them one after the other: the thigh's when both fail.
bool on_two_threads(const SensorPair& p) {
    return readable_on_a_thread(p.thigh.path) && readable_on_a_thread(p.shank.path);
}

template <class T>
std::pair<T, T> thigh_and_shank(bool two_threads, const std::function<T()>& thigh, const std::function<T()>& shank) {
    if (!two_threads) {
        T t = thigh();
        return {std::move(t), shank()};
    }
    std::optional<T> t, s;
    std::exception_ptr t_error, s_error;
    std::thread other([&] {
        try {
            s = shank();
        } catch (...) {
            s_error = std::current_exception();
        }
    });
    try {
        t = thigh();
    } catch (...) {
        t_error = std::current_exception();
    }
    other.join();
    if (t_error) std::rethrow_exception(t_error);
    if (s_error) std::rethrow_exception(s_error);
    return {std::move(*t), std::move(*s)};
}

}  // namespace

std::vector<AlignedSegment> read_aligned(const TrialInput& in, const std::vector<std::string>& outputs) {
    return read_aligned(in, resolve_inputs(in, outputs));
}

std::vector<AlignedSegment> read_aligned(const TrialInput& in, const SensorPair& p, AlignTrim* trimmed) {
    const auto [thigh, shank] = thigh_and_shank<ImuRecording>(on_two_threads(p),
        [&] { return read_imu(p.thigh.path, read_options(in, p.thigh.device)); },
        [&] { return read_imu(p.shank.path, read_options(in, p.shank.device)); });
    return align(thigh, shank, in.align, trimmed);
}

PairSources open_pair(const TrialInput& in, const std::vector<std::string>& outputs) {
    const SensorPair p = resolve_inputs(in, outputs);
    PairSources s;
    // Opened (headers, rate, formats read whole) at once, then each read ahead on its own thread
    // (large regular files, not HDF5: on_two_threads).
    const bool two_threads = on_two_threads(p);
    auto [thigh, shank] = thigh_and_shank<std::unique_ptr<ImuRowSource>>(two_threads,
        [&] { return open_imu_rows(p.thigh.path, read_options(in, p.thigh.device)); },
        [&] { return open_imu_rows(p.shank.path, read_options(in, p.shank.device)); });
    s.thigh = two_threads ? read_ahead(std::move(thigh)) : std::move(thigh);
    s.shank = two_threads ? read_ahead(std::move(shank)) : std::move(shank);
    s.align = in.align;
    return s;
}

SensorSource PairSources::thigh_source() const { return {thigh->source(), thigh->device_id(), thigh->rate_hz()}; }
SensorSource PairSources::shank_source() const { return {shank->source(), shank->device_id(), shank->rate_hz()}; }

std::size_t count_flag(const AlignedSegment& s, std::uint8_t f) {
    std::size_t n = 0;
    for (auto x : s.flags) n += (x & f) ? 1 : 0;
    return n;
}

const AlignedSegment& longest(const std::vector<AlignedSegment>& segs) {
    const AlignedSegment* best = &segs.front();
    for (const auto& s : segs)
        if (s.size() > best->size()) best = &s;
    return *best;
}

}  // namespace kneeimu
