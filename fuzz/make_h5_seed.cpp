// Writes the seed of fuzz_apdm_h5: a small APDM Opal .h5 (two sensors, 16 samples each, the layout
// src/read/apdm_h5.cpp reads), so the fuzzer starts past libhdf5's signature and into our reader.
// Usage: make_h5_seed OUT.h5   (run by fuzz/run.sh; the file is not committed)
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <vector>

#include <hdf5.h>

namespace {

void sensor(hid_t sensors, const char* id, const char* label, double gyr_x) {
    constexpr int n = 16;
    hid_t g = H5Gcreate2(sensors, id, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    std::vector<double> acc(3 * n), gyr(3 * n);
    std::vector<std::uint64_t> t(n);
    for (int i = 0; i < n; ++i) {
        acc[3 * i] = 0.1 * i;
        acc[3 * i + 1] = -9.81;
        gyr[3 * i] = gyr_x;
        gyr[3 * i + 1] = 0.01 * i;
        t[i] = 1550879504438281ull + std::uint64_t(i) * 7813ull;  // 128 Hz in microseconds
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
    put("Gyroscope", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, 2, d2, gyr.data());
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

}  // namespace

int main(int argc, char** argv) {
    if (argc != 2) {
        std::fprintf(stderr, "usage: make_h5_seed OUT.h5\n");
        return 2;
    }
    hid_t f = H5Fcreate(argv[1], H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
    if (f < 0) return 1;
    hid_t s = H5Gcreate2(f, "Sensors", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    sensor(s, "1234", "Right Upper Leg", 0.5);
    sensor(s, "5678", "Right Lower Leg", -0.25);
    H5Gclose(s);
    return H5Fclose(f) < 0 ? 1 : 0;
}
