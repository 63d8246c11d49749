// Loads kneeimu's modules (module.hpp) with dlopen.
#include "util/module.hpp"

#include <dlfcn.h>
#include <link.h>

#include <cstdlib>
#include <filesystem>
#include <mutex>
#include <string_view>
#include <system_error>
#include <vector>

#include <fmt/format.h>

#include "kneeimu/error.hpp"

namespace kneeimu::detail {
namespace {

namespace fs = std::filesystem;

/// Folder of the program or shared object this code is linked into: the kneeimu program, a test, or
/// the Python extension.
fs::path own_folder() {
    Dl_info info{};
    link_map* map = nullptr;
    std::error_code ec;
    if (dladdr1(reinterpret_cast<void*>(&own_folder), &info, reinterpret_cast<void**>(&map), RTLD_DL_LINKMAP) &&
        map && map->l_name && *map->l_name)
        return fs::weakly_canonical(map->l_name, ec).parent_path();
    // The main program (its link map has no name): the kernel's record of it, links resolved.
    return fs::read_symlink("/proc/self/exe", ec).parent_path();
}

/// Where a module is looked for, in order (docs/modules.md): $KNEEIMU_MODULE_DIR alone where it is
/// set; else beside the loading object's folder as installed (bin/ -> KNEEIMU_MODULE_RELDIR; also the
/// build tree's tests/ and bench/), below it (the build tree's program), and the folder itself (the
/// Python extension, which has its modules beside it).
std::vector<fs::path> module_folders() {
    const char* dir = std::getenv("KNEEIMU_MODULE_DIR");
    if (dir && *dir) return {fs::path(dir)};
    const fs::path own = own_folder();
    return {(own / KNEEIMU_MODULE_RELDIR).lexically_normal(), own / KNEEIMU_MODULE_SUBDIR, own};
}

}  // namespace

const void* module_entry(const char* file, const char* entry, const std::string& where, std::string_view purpose) {
    // dlopen and dlerror are not reentrant as a pair: one load at a time (batch runs trials on threads).
    static std::mutex mutex;
    const std::lock_guard lock(mutex);
    std::vector<std::string> looked;
    for (const fs::path& folder : module_folders()) {
        const fs::path path = folder / file;
        std::error_code ec;
        if (!fs::exists(path, ec)) {
            looked.push_back(folder.string());
            continue;
        }
        // Never closed: the module's code stays valid for the process (and LSan can name its frames).
        void* handle = dlopen(path.c_str(), RTLD_NOW | RTLD_LOCAL);
        if (!handle)
            throw Error(where, fmt::format("{} needs kneeimu's module {}, which cannot be loaded: {}", purpose, file,
                                           dlerror()));
        using Entry = const void* (*)();
        const auto fn = reinterpret_cast<Entry>(dlsym(handle, entry));
        const auto* api = fn ? static_cast<const ModuleHeader*>(fn()) : nullptr;
        if (!api)
            throw Error(where, fmt::format("{}: {} is not a kneeimu module (no {})", purpose, path.string(), entry));
        if (std::string_view(api->version) != KNEEIMU_MODULE_VERSION)
            throw Error(where, fmt::format("{}: {} is from another kneeimu build ({}; this program is {})", purpose,
                                           path.string(), api->version, KNEEIMU_MODULE_VERSION));
        return api;
    }
    throw Error(where, fmt::format("{} needs kneeimu's module {}, which is in none of {} (see KNEEIMU_MODULE_DIR)",
                                   purpose, file, fmt::join(looked, ", ")));
}

}  // namespace kneeimu::detail
