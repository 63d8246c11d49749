# kneeimu's modules (issue 16.4): parts built as shared objects that the program loads with dlopen
# on first use (src/util/module.cpp), so a command that needs neither HDF5 nor Ceres loads neither:
# `kneeimu --version`, `info` on a text export or `angle` with a saved calibration load no library
# beyond libstdc++ and fmt.
#
# Where a module is found (src/util/module.cpp; no other search): $KNEEIMU_MODULE_DIR where it is
# set; else relative to the folder of the program that loads it: ../lib/kneeimu (installed bin/, and
# the build tree's tests/ and bench/), lib/kneeimu (the build tree's kneeimu), or that folder itself
# (the Python extension, which has copies beside it). No RUNPATH is involved: CMake pads a build
# RUNPATH with an empty entry, which the dynamic loader reads as the current directory.
include(GNUInstallDirs)

# A module from another build (version, compiler, sanitizers) is refused with a message: its C++
# types need not match the program's.
set(KNEEIMU_MODULE_VERSION "${PROJECT_VERSION} ${CMAKE_CXX_COMPILER_ID}-${CMAKE_CXX_COMPILER_VERSION} sanitize=${_kneeimu_san}")
set(KNEEIMU_MODULE_INSTALL_DIR "${CMAKE_INSTALL_LIBDIR}/kneeimu")
set(KNEEIMU_MODULE_OUTPUT_DIR "${CMAKE_BINARY_DIR}/${KNEEIMU_MODULE_INSTALL_DIR}")
file(RELATIVE_PATH KNEEIMU_MODULE_RELDIR "/p/${CMAKE_INSTALL_BINDIR}" "/p/${KNEEIMU_MODULE_INSTALL_DIR}")

# Every module; what loads one depends on this target so that `cmake --build --target X` builds them.
add_custom_target(kneeimu_modules)

# kneeimu_module(NAME SOURCES ... DEPS ...): libkneeimu_NAME.so from SOURCES, linking DEPS (earlier
# stages, which must be position independent, and the module's own libraries). Only the entry point
# (KNEEIMU_MODULE_EXPORT) is exported: the module's copy of the stage code stays private to it.
# The sanitizer flags of cmake/sanitize.cmake apply to it as to every target.
function(kneeimu_module name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  set(t kneeimu_${name}_module)
  add_library(${t} MODULE ${ARG_SOURCES})
  set_target_properties(${t} PROPERTIES OUTPUT_NAME kneeimu_${name}
    LIBRARY_OUTPUT_DIRECTORY "${KNEEIMU_MODULE_OUTPUT_DIR}"
    CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON
    SKIP_BUILD_RPATH ON INSTALL_RPATH "")  # its libraries are in the system's folders
  target_include_directories(${t} PRIVATE ${PROJECT_SOURCE_DIR}/src)
  target_compile_definitions(${t} PRIVATE KNEEIMU_MODULE_VERSION="${KNEEIMU_MODULE_VERSION}")
  target_compile_options(${t} PRIVATE -Wall -Wextra)
  target_link_libraries(${t} PRIVATE ${ARG_DEPS} fmt::fmt)
  target_link_options(${t} PRIVATE LINKER:--exclude-libs,ALL)
  add_dependencies(kneeimu_modules ${t})
  install(TARGETS ${t} LIBRARY DESTINATION "${KNEEIMU_MODULE_INSTALL_DIR}")
endfunction()

# Every executable and module target defined in the given (added) directories depends on kneeimu_modules.
function(kneeimu_modules_for_consumers)
  foreach(dir IN LISTS ARGN)
    get_property(targets DIRECTORY ${dir} PROPERTY BUILDSYSTEM_TARGETS)
    foreach(t IN LISTS targets)
      get_target_property(type ${t} TYPE)
      if(type STREQUAL "EXECUTABLE" OR (type STREQUAL "MODULE_LIBRARY" AND NOT t MATCHES "^kneeimu_.*_module$"))
        add_dependencies(${t} kneeimu_modules)
      endif()
    endforeach()
  endforeach()
endfunction()
