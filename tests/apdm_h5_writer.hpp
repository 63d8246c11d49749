// Test helper (also used by fuzz/make_h5_seed.cpp): one sensor of an APDM Opal .h5, in the layout
// src/read/apdm_h5.cpp reads: /Sensors/<ID>/{Accelerometer, Gyroscope, Time, Configuration@"Label 0"}.
#pragma once

#include <cstdint>
#include <cstring>
#include <vector>

#include <hdf5.h>

namespace kneeimu::test {

/// n samples at ~128 Hz: acc (0.1 i, -9.81, 0), gyr (gyr_x, 0.01 i, 0); no Gyroscope if !with_gyr.
inline void h5_sensor(hid_t sensors, const char* id, const char* label, int n, bool with_gyr, double gyr_x) {
    hid_t g = H5Gcreate2(sensors, id, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    std::vector<double> acc(3 * n), gyr(3 * n);
    std::vector<std::uint64_t> t(n);
    for (int i = 0; i < n; ++i) {
        acc[3 * i] = 0.1 * i;
        acc[3 * i + 1] = -9.81;
        acc[3 * i + 2] = 0.0;
        gyr[3 * i] = gyr_x;
        gyr[3 * i + 1] = 0.01 * i;
        gyr[3 * i + 2] = 0.0;
        t[i] = 1550879504438281ull + std::uint64_t(i) * 7813ull;  // ~128 Hz in microseconds
    }
    hsize_t d2[2] = {hsize_t(n), 3}, d1[1] = {hsize_t(n)};
    auto put = [&](const char* name, hid_t type, hid_t mem, int rank, hsize_t* dims, const void* data) {
        hid_t sp = H5Screate_simple(rank, dims, nullptr);
        hid_t ds = H5Dcreate2(g, name, type, sp, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
        H5Dwrite(ds, mem, H5S_ALL, H5S_ALL, H5P_DEFAULT, data);
        H5Dclose(ds);
        H5Sclose(sp);
    };
    put("Accelerometer", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, 2, d2, acc.data());
    if (with_gyr) put("Gyroscope", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, 2, d2, gyr.data());
    put("Time", H5T_STD_U64LE, H5T_NATIVE_UINT64, 1, d1, t.data());
    hid_t cfg = H5Gcreate2(g, "Configuration", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    hid_t st = H5Tcopy(H5T_C_S1);
    H5Tset_size(st, std::strlen(label));
    hid_t sp = H5Screate(H5S_SCALAR);
    hid_t at = H5Acreate2(cfg, "Label 0", st, sp, H5P_DEFAULT, H5P_DEFAULT);
    H5Awrite(at, st, label);
    H5Aclose(at);
    H5Sclose(sp);
    H5Tclose(st);
    H5Gclose(cfg);
    H5Gclose(g);
}

}  // namespace kneeimu::test
