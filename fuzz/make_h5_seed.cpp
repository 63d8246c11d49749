// Writes the seed of fuzz_apdm_h5: a small APDM Opal .h5 (two sensors, 16 samples each, the layout
// src/read/apdm_h5.cpp reads), so the fuzzer starts past libhdf5's signature and into our reader.
// Usage: make_h5_seed OUT.h5   (run by fuzz/run.sh; the file is not committed)
#include <cstdio>

#include <hdf5.h>

#include "../tests/apdm_h5_writer.hpp"  // the layout the reader and its tests use

int main(int argc, char** argv) {
    if (argc != 2) {
        std::fprintf(stderr, "usage: make_h5_seed OUT.h5\n");
        return 2;
    }
    hid_t f = H5Fcreate(argv[1], H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
    if (f < 0) return 1;
    hid_t s = H5Gcreate2(f, "Sensors", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    kneeimu::test::h5_sensor(s, "1234", "Right Upper Leg", 16, true, 0.5);
    kneeimu::test::h5_sensor(s, "5678", "Right Lower Leg", 16, true, -0.25);
    H5Gclose(s);
    return H5Fclose(f) < 0 ? 1 : 0;
}
