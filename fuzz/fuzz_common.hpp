// Shared by the fuzz targets: the readers take paths, so each input is written to a file on
// tmpfs (/dev/shm, else $TMPDIR) that is reused for every run of one process.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>

#include <unistd.h>

namespace kneeimu_fuzz {

/// Writes `data` to <tmpfs>/kneeimu-fuzz-<pid>-<name> and returns that path.
inline const std::string& write_input(const std::uint8_t* data, std::size_t size, const char* name) {
    static std::string path;
    if (path.empty()) {
        const char* dir = access("/dev/shm", W_OK) == 0 ? "/dev/shm" : (std::getenv("TMPDIR") ? std::getenv("TMPDIR") : "/tmp");
        path = std::string(dir) + "/kneeimu-fuzz-" + std::to_string(getpid()) + "-" + name;
        std::atexit([] { std::remove(path.c_str()); });
    }
    std::FILE* f = std::fopen(path.c_str(), "wb");
    if (!f) std::abort();
    if (size && std::fwrite(data, 1, size, f) != size) std::abort();
    std::fclose(f);
    return path;
}

}  // namespace kneeimu_fuzz
