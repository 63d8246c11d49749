// Reading stage: APDM Opal HDF5 (.h5) files, through the HDF5 C API. Built as the module
// libkneeimu_apdm_h5.so (apdm_h5_module.hpp), so only a command that reads an .h5 file loads libhdf5.
// Layout: /Sensors/<ID>/Accelerometer (N x 3, m/s^2), /Sensors/<ID>/Gyroscope (N x 3, rad/s),
// /Sensors/<ID>/Time (N, microseconds), /Sensors/<ID>/Configuration with attribute "Label 0".
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <hdf5.h>

#include "kneeimu/error.hpp"
#include "kneeimu/read.hpp"
#include "read/apdm_h5_module.hpp"
#include "read/input_file.hpp"
#include "read/readers.hpp"
#include "read/text_util.hpp"

namespace kneeimu::detail {
namespace {

/// Closes an HDF5 handle on scope exit.
struct H5Handle {
    hid_t id = -1;
    herr_t (*close)(hid_t) = nullptr;
    H5Handle(hid_t i, herr_t (*c)(hid_t)) : id(i), close(c) {}
    ~H5Handle() {
        if (id >= 0 && close) close(id);
    }
    H5Handle(const H5Handle&) = delete;
    H5Handle& operator=(const H5Handle&) = delete;
};

/// Reads a dataset as doubles; returns dims.
std::vector<double> read_doubles(hid_t group, const char* name, std::vector<hsize_t>& dims, const std::string& where) {
    if (H5Lexists(group, name, H5P_DEFAULT) <= 0) throw Error(where, fmt::format("no dataset {}", name));
    H5Handle ds(H5Dopen2(group, name, H5P_DEFAULT), H5Dclose);
    if (ds.id < 0) throw Error(where, fmt::format("cannot open dataset {}", name));
    H5Handle sp(H5Dget_space(ds.id), H5Sclose);
    const int rank = H5Sget_simple_extent_ndims(sp.id);
    if (rank < 1 || rank > 2) throw Error(where, fmt::format("dataset {} has rank {}, expected 1 or 2", name, rank));
    dims.assign(static_cast<std::size_t>(rank), 0);
    H5Sget_simple_extent_dims(sp.id, dims.data(), nullptr);
    // A corrupted dataspace can claim any size: the values must fit in what the file stores
    // (deflate expands a byte into at most ~130 doubles; 1024 leaves room), else it is no data.
    std::size_t n = 1;
    for (auto d : dims)
        if (__builtin_mul_overflow(n, static_cast<std::size_t>(d), &n))
            throw Error(where, fmt::format("dataset {} claims more values than can exist: corrupted file", name));
    const hsize_t stored = H5Dget_storage_size(ds.id);
    if (n > (std::size_t{1} << 16) && n / 1024 > stored)
        throw Error(where, fmt::format("dataset {} claims {} values in {} bytes of storage: corrupted file", name, n,
                                       static_cast<unsigned long long>(stored)));
    // What libhdf5 allocates to read comes from the file too: the element type (converted to double)
    // and, for a chunked dataset, the chunk. APDM writes 8-byte numbers in small chunks; anything
    // far off is a corrupted file (a fuzzed one made libhdf5 allocate 4 GB for a 9 KB file).
    H5Handle ty(H5Dget_type(ds.id), H5Tclose);
    const H5T_class_t cls = ty.id < 0 ? H5T_NO_CLASS : H5Tget_class(ty.id);
    const std::size_t type_size = ty.id < 0 ? 0 : H5Tget_size(ty.id);
    // Only the standard IEEE float and integer types: libhdf5's soft conversion of a float type with
    // odd bit fields smashed its own stack on a fuzzed file (H5T__bit_get_d).
    bool standard = false;
    if (ty.id >= 0 && (cls == H5T_FLOAT || cls == H5T_INTEGER))
        for (hid_t t : {H5T_IEEE_F32LE, H5T_IEEE_F32BE, H5T_IEEE_F64LE, H5T_IEEE_F64BE, H5T_STD_I8LE, H5T_STD_I8BE,
                        H5T_STD_U8LE, H5T_STD_U8BE, H5T_STD_I16LE, H5T_STD_I16BE, H5T_STD_U16LE, H5T_STD_U16BE,
                        H5T_STD_I32LE, H5T_STD_I32BE, H5T_STD_U32LE, H5T_STD_U32BE, H5T_STD_I64LE, H5T_STD_I64BE,
                        H5T_STD_U64LE, H5T_STD_U64BE})
            standard = standard || H5Tequal(ty.id, t) > 0;
    if (!standard || type_size == 0 || type_size > 8)
        throw Error(where, fmt::format("dataset {} does not hold standard numbers (IEEE float or integer, at most "
                                       "8 bytes): corrupted file",
                                       name));
    H5Handle plist(H5Dget_create_plist(ds.id), H5Pclose);
    const H5D_layout_t layout = plist.id >= 0 ? H5Pget_layout(plist.id) : H5D_LAYOUT_ERROR;
    const hsize_t need_bytes = static_cast<hsize_t>(n) * type_size;
    if ((layout == H5D_COMPACT || layout == H5D_CONTIGUOUS) && n > 0 && stored < need_bytes)
        // Uncompressed storage holds every value; libhdf5 1.10.8 crashed (SIGSEGV in H5Dread) on a
        // fuzzed file whose compact dataset stored none.
        throw Error(where, fmt::format("dataset {}: {} values but {} bytes stored: corrupted file", name, n,
                                       static_cast<unsigned long long>(stored)));
    if (layout == H5D_CONTIGUOUS && n > 0) {
        // A contiguous dataset's values lie inside the file.
        H5Handle file(H5Iget_file_id(ds.id), H5Fclose);
        hsize_t file_size = 0;
        const haddr_t offset = H5Dget_offset(ds.id);
        const hsize_t need = static_cast<hsize_t>(n) * type_size;
        if (file.id < 0 || H5Fget_filesize(file.id, &file_size) < 0 || offset == HADDR_UNDEF || stored < need ||
            offset > file_size || need > file_size - offset)
            throw Error(where, fmt::format("dataset {}: its {} values are not stored in the file: corrupted file",
                                           name, n));
    }
    if (layout == H5D_CHUNKED) {
        hsize_t chunk[2] = {0, 0};
        const int crank = H5Pget_chunk(plist.id, 2, chunk);
        std::size_t chunk_values = 1;
        for (int k = 0; k < crank && k < 2; ++k) chunk_values *= static_cast<std::size_t>(std::min<hsize_t>(chunk[k], 1u << 30));
        if (crank < 1 || crank > 2 || chunk_values > (std::size_t{1} << 24))
            throw Error(where, fmt::format("dataset {} has an implausible chunk layout: corrupted file", name));
    }
    std::vector<double> v(n);
    if (n > 0 && H5Dread(ds.id, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data()) < 0)
        throw Error(where, fmt::format("cannot read dataset {} as numbers", name));
    return v;
}

std::string read_label(hid_t sensor) {
    if (H5Lexists(sensor, "Configuration", H5P_DEFAULT) <= 0) return {};
    H5Handle obj(H5Oopen(sensor, "Configuration", H5P_DEFAULT), H5Oclose);
    if (obj.id < 0 || H5Aexists(obj.id, "Label 0") <= 0) return {};
    H5Handle at(H5Aopen(obj.id, "Label 0", H5P_DEFAULT), H5Aclose);
    H5Handle ty(H5Aget_type(at.id), H5Tclose);
    if (H5Tget_class(ty.id) != H5T_STRING) return {};
    if (H5Tis_variable_str(ty.id) > 0) {
        char* s = nullptr;
        H5Handle mt(H5Tcopy(H5T_C_S1), H5Tclose);
        H5Tset_size(mt.id, H5T_VARIABLE);
        if (H5Aread(at.id, mt.id, &s) < 0 || !s) return {};
        std::string r(s);
        H5free_memory(s);
        return r;
    }
    const std::size_t sz = H5Tget_size(ty.id);
    std::string r(sz, '\0');
    if (H5Aread(at.id, ty.id, r.data()) < 0) return {};
    r.resize(std::strlen(r.c_str()));
    while (!r.empty() && r.back() == ' ') r.pop_back();
    return r;
}

MultiRead read_h5_devices(const std::string& path, const ReadOptions& o) {
    H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);  // errors are reported as kneeimu::Error
    // libhdf5 opens the path itself (and seeks in it): a pipe's bytes, already taken by format
    // detection, are not there for it.
    if (is_non_regular_input(path))
        throw Error(path, "an APDM .h5 file must be a regular file (HDF5 needs to seek), not a pipe, FIFO or "
                          "device: save it to a file and give that");
    if (H5Fis_hdf5(path.c_str()) <= 0) throw Error(path, "not an HDF5 file");
    H5Handle file(H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT), H5Fclose);
    if (file.id < 0) throw Error(path, "cannot open as HDF5");
    if (H5Lexists(file.id, "Sensors", H5P_DEFAULT) <= 0)
        throw Error(path, "HDF5 file without a /Sensors group: not an APDM Opal .h5");
    H5Handle sensors(H5Gopen2(file.id, "Sensors", H5P_DEFAULT), H5Gclose);
    H5G_info_t info;
    if (sensors.id < 0 || H5Gget_info(sensors.id, &info) < 0) throw Error(path, "cannot read the /Sensors group");
    // A corrupted group can claim any number of links (each then fails slowly): an Opal set has
    // at most a few dozen sensors.
    constexpr hsize_t kMaxSensors = 1024;
    if (info.nlinks > kMaxSensors)
        throw Error(path, fmt::format("/Sensors claims {} entries (at most {} expected): corrupted file",
                                      static_cast<unsigned long long>(info.nlinks), kMaxSensors));
    MultiRead out;
    for (hsize_t i = 0; i < info.nlinks; ++i) {
        char name[256] = {0};
        if (H5Lget_name_by_idx(sensors.id, ".", H5_INDEX_NAME, H5_ITER_INC, i, name, sizeof name, H5P_DEFAULT) < 0)
            throw Error(path, fmt::format("cannot read the name of entry {} of /Sensors: corrupted file",
                                          static_cast<unsigned long long>(i)));
        const std::string where = fmt::format("{}:/Sensors/{}", path, name);
        H5Handle s(H5Gopen2(sensors.id, name, H5P_DEFAULT), H5Gclose);
        if (s.id < 0) continue;
        std::vector<hsize_t> da, dg, dt;
        if (H5Lexists(s.id, "Accelerometer", H5P_DEFAULT) <= 0 || H5Lexists(s.id, "Gyroscope", H5P_DEFAULT) <= 0)
            throw Error(where, fmt::format("no {} dataset: kneeimu needs Accelerometer and Gyroscope",
                                           H5Lexists(s.id, "Accelerometer", H5P_DEFAULT) <= 0 ? "Accelerometer"
                                                                                               : "Gyroscope"));
        const auto acc = read_doubles(s.id, "Accelerometer", da, where);
        const auto gyr = read_doubles(s.id, "Gyroscope", dg, where);
        const auto t = read_doubles(s.id, "Time", dt, where);
        if (da.size() != 2 || da[1] != 3 || dg.size() != 2 || dg[1] != 3)
            throw Error(where, "Accelerometer and Gyroscope must be N x 3");
        if (da[0] != dg[0] || t.size() != da[0])
            throw Error(where, fmt::format("Accelerometer ({}), Gyroscope ({}) and Time ({}) lengths differ", da[0],
                                           dg[0], t.size()));
        DeviceRead dr;
        ImuRecording& r = dr.rec;
        r.source = path;
        r.device_id = name;
        dr.label = read_label(s.id);
        std::vector<double> ts(t.size());
        for (std::size_t k = 0; k < t.size(); ++k) ts[k] = (t[k] - t.front()) * 1e-6;  // offset first: epoch us
        for (std::size_t k = 0; k < t.size(); ++k) {
            Eigen::Vector3d a(acc[3 * k], acc[3 * k + 1], acc[3 * k + 2]);
            Eigen::Vector3d g(gyr[3 * k], gyr[3 * k + 1], gyr[3 * k + 2]);
            for (int c = 0; c < 3; ++c) {
                if (!std::isfinite(a[c])) a[c] = std::nan("");
                if (!std::isfinite(g[c])) g[c] = std::nan("");
            }
            r.acc_m_s2.push_back(a);
            r.gyr_rad_s.push_back(g);
            r.line.push_back(k + 1);  // sample index
        }
        if (r.acc_m_s2.empty()) throw Error(where, "no samples");
        // Not 1 / the median step: times rounded to whole microseconds at 128 Hz alternate 7812 and
        // 7813 us, and the median of those drifts a sample every minute (a lost packet or an error).
        const double file_rate = detail::time_column_rate(ts).value_or(0.0);
        r.rate_hz = resolve_rate(where, file_rate, "its Time dataset", o.rate_hz);
        counters_from_time(r, ts);
        r.clock_start_s = t.front() * 1e-6;  // ts was offset to its first time: the sensor's clock [s]
        dr.rate_origin = file_rate > 0 ? "Time dataset" : "--rate";
        dr.channels = {"Accelerometer [m/s^2]", "Gyroscope [rad/s]"};
        out.devices.push_back(std::move(dr));
    }
    if (out.devices.empty()) throw Error(path, "/Sensors holds no sensor group");
    return out;
}

const ApdmH5Module kModule{{KNEEIMU_MODULE_VERSION}, &read_h5_devices};

}  // namespace
}  // namespace kneeimu::detail

extern "C" KNEEIMU_MODULE_EXPORT const void* kneeimu_apdm_h5_module() { return &kneeimu::detail::kModule; }
