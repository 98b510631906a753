cmake_minimum_required(VERSION 3.22)
project(r2r VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(R2R_BUILD_TESTS "Build the unit tests" ON)
option(R2R_BUILD_BENCH "Build the benchmarks" ON)
option(R2R_BUILD_EXAMPLES "Build the C++ examples (examples/*.cpp)" ON)
option(R2R_NATIVE "Compile the project's own targets for the host CPU (-march=native)" ON)
# Unity builds of the r2r tool (batches of its command files) and of r2r_tests (one translation unit
# per test folder, tests/CMakeLists.txt): their files share one parse and one template instantiation
# of the headers (GoogleTest, Eigen, the project's), most of their compile time. The libraries are
# compiled file by file (the objects users link and the paper's results come from), except in the
# asan preset (CMAKE_UNITY_BUILD). docs/testing.md, "Build time".
option(R2R_UNITY "Unity builds of the r2r tool and the test binary" ON)
set(R2R_SANITIZE "" CACHE STRING "Sanitizers for the project's targets, e.g. address,undefined")
set(R2R_MPPI_BACKEND "auto" CACHE STRING "CPU ISA paths of the fast MPPI built: auto (portable, plus avx512 when the compiler flags enable AVX-512F/DQ), avx512 (both; an error without AVX-512) or portable (only)")
set_property(CACHE R2R_MPPI_BACKEND PROPERTY STRINGS auto avx512 portable)

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(tomlplusplus REQUIRED)
find_package(CLI11 REQUIRED)
find_path(RANDOM123_INCLUDE_DIR Random123/philox.h REQUIRED)
find_package(Threads REQUIRED)
find_package(PkgConfig)
if(PkgConfig_FOUND)
  pkg_check_modules(IPOPT IMPORTED_TARGET ipopt)
endif()

# Warnings and CPU flags stay private to the project's own targets.
add_library(r2r_flags INTERFACE)
target_compile_options(r2r_flags INTERFACE -Wall -Wextra -Wpedantic -Wshadow -Wno-unused-parameter)
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
  # Two known GCC 12 false positives, silenced once for every target instead of per file:
  #  * -Wmaybe-uninitialized inside avx512fintrin.h: the intrinsics' `__m512 __Y = __Y;`
  #    (_mm512_undefined_*) reached through Eigen's AVX-512 packet math and our kernels
  #    (GCC bug 105593, fixed in GCC 13); ~580 warnings per build.
  #  * -Wrestrict inside std::string's operator+ (char_traits::copy) at -O3 (GCC bug 105329).
  target_compile_options(r2r_flags INTERFACE -Wno-maybe-uninitialized -Wno-restrict)
endif()
if(R2R_NATIVE)
  target_compile_options(r2r_flags INTERFACE -march=native)
endif()
if(CMAKE_UNITY_BUILD AND CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  # In a unity build (the asan preset) GCC takes each included source for a header and warns that a
  # class of a public header (NmpcController::Impl) holds a type of the source's anonymous namespace.
  target_compile_options(r2r_flags INTERFACE -Wno-subobject-linkage)
endif()
# The libraries are position-independent so that the Python module links them (python/). GCC:
# without semantic interposition -fPIC inlines and optimises as -fPIE (Debian's default), so the
# CLI's code and results are those of a non-PIC build.
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  target_compile_options(r2r_flags INTERFACE -fno-semantic-interposition)
endif()

# The fast MPPI's CPU ISA paths (src/core/mppi/backend.hpp, backend/<isa>/): the portable path always;
# the AVX-512 path too when the project's compiler flags (R2R_NATIVE on this CPU) enable AVX-512F
# and AVX-512DQ ("auto") or by request ("avx512"). MppiSettings::isa picks one at run time.
if(R2R_MPPI_BACKEND STREQUAL "auto")
  include(CheckCXXSourceCompiles)
  if(R2R_NATIVE)
    set(CMAKE_REQUIRED_FLAGS "-march=native")
  else()
    set(CMAKE_REQUIRED_FLAGS "")
  endif()
  check_cxx_source_compiles("
    #if !(defined(__AVX512F__) && defined(__AVX512DQ__))
    #error no AVX-512
    #endif
    int main() { return 0; }" R2R_HAVE_AVX512)
  unset(CMAKE_REQUIRED_FLAGS)
  if(R2R_HAVE_AVX512)
    set(R2R_MPPI_BACKEND_RESOLVED avx512)
  else()
    set(R2R_MPPI_BACKEND_RESOLVED portable)
  endif()
elseif(R2R_MPPI_BACKEND STREQUAL "avx512" OR R2R_MPPI_BACKEND STREQUAL "portable")
  set(R2R_MPPI_BACKEND_RESOLVED ${R2R_MPPI_BACKEND})
else()
  message(FATAL_ERROR "R2R_MPPI_BACKEND must be auto, avx512 or portable (got '${R2R_MPPI_BACKEND}')")
endif()
if(R2R_MPPI_BACKEND_RESOLVED STREQUAL "avx512")
  set(R2R_MPPI_ISAS avx512 portable)
else()
  set(R2R_MPPI_ISAS portable)
endif()
message(STATUS "r2r: MPPI CPU paths ${R2R_MPPI_ISAS} (isa = auto: ${R2R_MPPI_BACKEND_RESOLVED} on a CPU with AVX-512F/DQ)")
if(R2R_SANITIZE)
  target_compile_options(r2r_flags INTERFACE -fsanitize=${R2R_SANITIZE} -fno-omit-frame-pointer -fno-sanitize-recover=all)
  target_link_options(r2r_flags INTERFACE -fsanitize=${R2R_SANITIZE})
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
    # The sanitizer preset's -O1 inlines the intrinsics' `__m512 __Y = __Y;` in contexts where GCC 12
    # reports GCC bug 105593 (above) as -Wuninitialized instead of -Wmaybe-uninitialized: ~680
    # warnings per build from Eigen's AVX-512 packets. The optimised build keeps -Wuninitialized.
    target_compile_options(r2r_flags INTERFACE -Wno-uninitialized)
  endif()
endif()

# ---- CUDA backend of MPPI (src/core/mppi/backend/cuda/, docs/mppi.md "CUDA backend") ----
# R2R_CUDA defaults to ON when nvcc is found (on PATH, $CUDA_PATH/bin or /usr/local/cuda/bin).
# The kernels (engine.cu) are compiled for CMAKE_CUDA_ARCHITECTURES (default 90: sm_90 code for
# the H100 plus compute_90 PTX, which newer GPUs JIT-compile). Without it the backend is absent
# and backend = "cuda" is refused at validation.
find_program(R2R_NVCC nvcc HINTS ENV CUDA_PATH PATH_SUFFIXES bin PATHS /usr/local/cuda/bin)
if(R2R_NVCC)
  set(R2R_CUDA_DEFAULT ON)
else()
  set(R2R_CUDA_DEFAULT OFF)
endif()
option(R2R_CUDA "Build the CUDA backend of MPPI (needs nvcc)" ${R2R_CUDA_DEFAULT})
if(R2R_CUDA)
  if(NOT CMAKE_CUDA_COMPILER AND R2R_NVCC)
    set(CMAKE_CUDA_COMPILER ${R2R_NVCC})
  endif()
  if(NOT DEFINED CMAKE_CUDA_ARCHITECTURES)
    set(CMAKE_CUDA_ARCHITECTURES 90)
  endif()
  enable_language(CUDA)
  set(CMAKE_CUDA_STANDARD 17)  # the kernels need C++17 only (CMake 3.25 does not know nvcc 13's C++20)
  set(CMAKE_CUDA_STANDARD_REQUIRED ON)
  find_package(CUDAToolkit REQUIRED)
  # The kernels, without the project's host flags (-march, -W...): their objects go into r2r_core.
  add_library(r2r_cuda_objs OBJECT ${PROJECT_SOURCE_DIR}/src/core/mppi/backend/cuda/engine.cu)
  target_include_directories(r2r_cuda_objs PRIVATE ${PROJECT_SOURCE_DIR}/include ${PROJECT_SOURCE_DIR}/src/core
                             ${RANDOM123_INCLUDE_DIR})
  target_compile_options(r2r_cuda_objs PRIVATE $<$<COMPILE_LANGUAGE:CUDA>:-Xcompiler=-Wall>)
  message(STATUS "r2r: MPPI CUDA backend ON (${CMAKE_CUDA_COMPILER}, architectures ${CMAKE_CUDA_ARCHITECTURES})")
else()
  message(STATUS "r2r: MPPI CUDA backend OFF")
endif()

# Core: model, controllers, simulation, metrics. No file I/O, no CLI. One folder per concept
# (README "Layout"); private headers are included by their folder ("model/plant_effects.hpp").
set(R2R_CORE_FOLDERS model control cost mpc qp eval util)
list(TRANSFORM R2R_CORE_FOLDERS REPLACE "(.+)" "${PROJECT_SOURCE_DIR}/src/core/\\1/*.cpp" OUTPUT_VARIABLE R2R_CORE_GLOBS)
file(GLOB R2R_CORE_FOLDER_SOURCES CONFIGURE_DEPENDS ${R2R_CORE_GLOBS})
file(GLOB R2R_CORE_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/src/core/mppi/*.cpp
     ${PROJECT_SOURCE_DIR}/src/core/mppi/backend/cuda/*.cpp)
list(APPEND R2R_CORE_SOURCES ${R2R_CORE_FOLDER_SOURCES})
add_library(r2r_core ${R2R_CORE_SOURCES})
# The fast MPPI's CPU backends (src/core/mppi/backend.hpp): the kernels of each folder
# src/core/mppi/backend/<isa>/ in their own object library, linked into r2r_core. The phase files
# (src/core/mppi/*.cpp) are compiled once, in r2r_core, and call the kernels of the backend that
# MppiSettings::isa resolves to. Every object here is compiled with the same flags (r2r_flags),
# so the inline kernels the backends share with the phase files (kernels.hpp, lanes.hpp, Eigen)
# are one definition; a backend that ever gets its own -m flags (on its object library only, never
# on the installed package's consumers) must keep those inline functions in its own namespace.
foreach(isa ${R2R_MPPI_ISAS})
  file(GLOB r2r_backend_sources CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/src/core/mppi/backend/${isa}/*.cpp)
  add_library(r2r_mppi_${isa} OBJECT ${r2r_backend_sources})
  target_include_directories(r2r_mppi_${isa} PRIVATE ${PROJECT_SOURCE_DIR}/include ${PROJECT_BINARY_DIR}/include
                             ${RANDOM123_INCLUDE_DIR})
  target_link_libraries(r2r_mppi_${isa} PRIVATE Eigen3::Eigen r2r_flags)
  target_compile_definitions(r2r_mppi_${isa} PRIVATE EIGEN_MAX_ALIGN_BYTES=64 EIGEN_MAX_STATIC_ALIGN_BYTES=64)
  target_sources(r2r_core PRIVATE $<TARGET_OBJECTS:r2r_mppi_${isa}>)
endforeach()
if(TARGET r2r_mppi_avx512)
  target_compile_definitions(r2r_core PRIVATE R2R_MPPI_HAVE_AVX512_PATH=1)
endif()
if(R2R_CUDA)
  target_sources(r2r_core PRIVATE $<TARGET_OBJECTS:r2r_cuda_objs>)
  target_compile_definitions(r2r_core PRIVATE R2R_HAVE_CUDA=1)
  target_link_libraries(r2r_core PRIVATE CUDA::cudart_static)
endif()
add_library(r2r::core ALIAS r2r_core)
target_include_directories(r2r_core PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>)
target_include_directories(r2r_core PRIVATE ${RANDOM123_INCLUDE_DIR} ${PROJECT_SOURCE_DIR}/src/core)
target_link_libraries(r2r_core PUBLIC Eigen3::Eigen Threads::Threads PRIVATE $<BUILD_INTERFACE:r2r_flags>)
# No CPU flag is forced on consumers: the ISA flags stay private (r2r_flags). What must agree across
# the library boundary is Eigen's alignment (it sets the layout of fixed-size members and how Eigen
# frees what it allocated), so it is fixed to 64 bytes -- the value -march=native gives on an
# AVX-512 CPU, the largest any x86 ISA needs -- for the library and everything that links it.
# The ISA the library was built with is recorded in r2r::build_info() (include/r2r/build_info.hpp).
set(R2R_EIGEN_DEFINITIONS EIGEN_MAX_ALIGN_BYTES=64 EIGEN_MAX_STATIC_ALIGN_BYTES=64)
target_compile_definitions(r2r_core PUBLIC ${R2R_EIGEN_DEFINITIONS})
if(R2R_NATIVE)
  set(R2R_BUILD_ISA "-march=native")
else()
  set(R2R_BUILD_ISA "compiler default")
endif()
set(R2R_BUILD_COMPILER "${CMAKE_CXX_COMPILER_ID} ${CMAKE_CXX_COMPILER_VERSION}")
configure_file(${PROJECT_SOURCE_DIR}/src/core/util/build_config.hpp.in ${PROJECT_BINARY_DIR}/include/r2r/build_config.hpp @ONLY)
target_include_directories(r2r_core PUBLIC $<BUILD_INTERFACE:${PROJECT_BINARY_DIR}/include>)

# I/O: scenario files (TOML), CSV.
file(GLOB R2R_IO_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/src/io/*/*.cpp)  # toml, settings, scenario, factory, output
add_library(r2r_io ${R2R_IO_SOURCES})
add_library(r2r::io ALIAS r2r_io)
target_link_libraries(r2r_io PUBLIC r2r_core PRIVATE tomlplusplus::tomlplusplus $<BUILD_INTERFACE:r2r_flags>)
target_include_directories(r2r_io PRIVATE ${PROJECT_SOURCE_DIR}/src/io)

# Optional NMPC reference controller built on Ipopt (offline quality bound).
if(IPOPT_FOUND)
  file(GLOB R2R_NMPC_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/src/nmpc/*.cpp)
  if(R2R_NMPC_SOURCES)
    add_library(r2r_nmpc ${R2R_NMPC_SOURCES})
    add_library(r2r::nmpc ALIAS r2r_nmpc)
    target_link_libraries(r2r_nmpc PUBLIC r2r_core PRIVATE PkgConfig::IPOPT $<BUILD_INTERFACE:r2r_flags>)
    target_compile_definitions(r2r_nmpc PUBLIC R2R_HAVE_NMPC=1)
  endif()
endif()
# make_controller builds "nmpc" when the NMPC library exists; r2r_nmpc is installed and exported
# with r2r_io, so the installed r2r::io brings it (and Ipopt) along.
if(TARGET r2r_nmpc)
  target_link_libraries(r2r_io PRIVATE r2r_nmpc)
endif()

# --- issue 22 (fieldbus): Modbus TCP virtual line and controller service (docs/fieldbus.md) ---
pkg_check_modules(MODBUS REQUIRED IMPORTED_TARGET libmodbus)
file(GLOB R2R_FIELDBUS_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/src/fieldbus/*.cpp)
add_library(r2r_fieldbus ${R2R_FIELDBUS_SOURCES})
add_library(r2r::fieldbus ALIAS r2r_fieldbus)
target_link_libraries(r2r_fieldbus PUBLIC r2r_io PRIVATE PkgConfig::MODBUS $<BUILD_INTERFACE:r2r_flags>)
target_include_directories(r2r_fieldbus PRIVATE ${PROJECT_SOURCE_DIR}/src/core)  # util/clock.hpp
# --- end issue 22 ---

# Study engine (src/study, include/r2r/study.hpp; docs/study.md): suites, shards, manifests, merge,
# reports. r2r study / paper / merge and Python's r2r.run_suite call it.
file(GLOB R2R_STUDY_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/src/study/*.cpp)
add_library(r2r_study ${R2R_STUDY_SOURCES})
add_library(r2r::study ALIAS r2r_study)
target_link_libraries(r2r_study PUBLIC r2r_io PRIVATE $<BUILD_INTERFACE:r2r_flags>)

# Command-line tool.
file(GLOB R2R_APP_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/app/*.cpp)
add_executable(r2r ${R2R_APP_SOURCES})
set_target_properties(r2r PROPERTIES UNITY_BUILD ${R2R_UNITY})
target_link_libraries(r2r PRIVATE r2r_study r2r_io r2r_fieldbus CLI11::CLI11 $<BUILD_INTERFACE:r2r_flags>)
if(TARGET r2r_nmpc)
  target_link_libraries(r2r PRIVATE r2r_nmpc)
endif()
# Data files (scenarios/, suites/, scripts/plot_paper.py): found relative to the executable, in
# <prefix>/share/r2r when installed, in the source tree when run from the build tree.
include(GNUInstallDirs)
file(RELATIVE_PATH R2R_APP_DATA_REL ${CMAKE_INSTALL_PREFIX}/${CMAKE_INSTALL_BINDIR}
     ${CMAKE_INSTALL_PREFIX}/${CMAKE_INSTALL_DATADIR}/r2r)
target_compile_definitions(r2r PRIVATE R2R_APP_DATA_REL="${R2R_APP_DATA_REL}"
  R2R_APP_BUILD_DIR="$<TARGET_FILE_DIR:r2r>" R2R_APP_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# ---- Identification (issue 21): excitation design and grey-box fit of the line parameters with
# Ceres (src/ident, include/r2r/ident; docs/identification.md). Used by `r2r excite` /
# `r2r identify` and the tests.
find_package(Ceres REQUIRED)
# The Ceres solve is its own shared object, compiled with Ceres' Eigen configuration (not the
# project's EIGEN_MAX_ALIGN_BYTES=64 nor -march=native) and binding to its own copies of Eigen's
# inline functions; it exchanges plain arrays only (src/ident/solver/segment_solver.hpp says why).
add_library(r2r_ident_solver SHARED ${PROJECT_SOURCE_DIR}/src/ident/solver/ceres_solver.cpp)
target_include_directories(r2r_ident_solver PRIVATE ${PROJECT_SOURCE_DIR}/include)
target_link_libraries(r2r_ident_solver PRIVATE Ceres::ceres)
target_compile_options(r2r_ident_solver PRIVATE -Wall -Wextra -Wpedantic -Wshadow -Wno-unused-parameter)
set_target_properties(r2r_ident_solver PROPERTIES CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)
target_link_options(r2r_ident_solver PRIVATE -Wl,-Bsymbolic -Wl,--exclude-libs,ALL)
if(R2R_SANITIZE)
  target_compile_options(r2r_ident_solver PRIVATE -fsanitize=${R2R_SANITIZE} -fno-omit-frame-pointer -fno-sanitize-recover=all)
  target_link_options(r2r_ident_solver PRIVATE -fsanitize=${R2R_SANITIZE})
endif()
file(GLOB R2R_IDENT_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/src/ident/*.cpp)
add_library(r2r_ident ${R2R_IDENT_SOURCES})
add_library(r2r::ident ALIAS r2r_ident)
target_link_libraries(r2r_ident PUBLIC r2r_io PRIVATE r2r_ident_solver tomlplusplus::tomlplusplus $<BUILD_INTERFACE:r2r_flags>)
target_link_libraries(r2r PRIVATE r2r_ident)
install(TARGETS r2r_ident_solver LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
set_property(TARGET r2r APPEND PROPERTY INSTALL_RPATH "$ORIGIN/../${CMAKE_INSTALL_LIBDIR}")
# ---- end identification

if(R2R_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(R2R_BUILD_BENCH)
  find_package(benchmark REQUIRED)
  add_subdirectory(bench)
endif()

# Python package r2r (python/, docs/python.md). Not in sanitizer builds: an ASan'd extension cannot
# be loaded by a normal interpreter.
option(R2R_BUILD_PYTHON "Build the Python package when Python 3, numpy and pybind11 are found" ON)
if(R2R_BUILD_PYTHON AND R2R_SANITIZE)
  message(STATUS "r2r Python package: skipped in sanitizer builds (R2R_SANITIZE = ${R2R_SANITIZE})")
elseif(R2R_BUILD_PYTHON)
  add_subdirectory(python)
endif()

file(GLOB R2R_EXAMPLES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/examples/*.cpp)
if(NOT R2R_BUILD_EXAMPLES)
  set(R2R_EXAMPLES)
endif()
foreach(src ${R2R_EXAMPLES})
  get_filename_component(name ${src} NAME_WE)
  add_executable(example_${name} ${src})
  target_link_libraries(example_${name} PRIVATE r2r_core $<BUILD_INTERFACE:r2r_flags>)
endforeach()

# Installation: headers, libraries, the CLI and a CMake package (find_package(r2r) -> r2r::core,
# r2r::io, r2r::nmpc when built). Consumers get no CPU flags (see r2r_core above).
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)
set_target_properties(r2r_core PROPERTIES EXPORT_NAME core)
set_target_properties(r2r_io PROPERTIES EXPORT_NAME io)
set_target_properties(r2r_study PROPERTIES EXPORT_NAME study)
set(R2R_INSTALL_LIBS r2r_core r2r_io r2r_study)
if(TARGET r2r_nmpc)
  set_target_properties(r2r_nmpc PROPERTIES EXPORT_NAME nmpc)
  list(APPEND R2R_INSTALL_LIBS r2r_nmpc)
endif()
install(TARGETS ${R2R_INSTALL_LIBS} EXPORT r2rTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(TARGETS r2r RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY scenarios suites DESTINATION ${CMAKE_INSTALL_DATADIR}/r2r)
install(PROGRAMS scripts/plot_paper.py DESTINATION ${CMAKE_INSTALL_DATADIR}/r2r/scripts)
# Every installed header's library is installed: nmpc.hpp only with r2r_nmpc; r2r/fieldbus/ (issue 22)
# is not installed (r2r_fieldbus is linked into the r2r tool only).
if(TARGET r2r_nmpc)
  install(DIRECTORY include/r2r DESTINATION ${CMAKE_INSTALL_INCLUDEDIR} PATTERN fieldbus EXCLUDE)
else()
  install(DIRECTORY include/r2r DESTINATION ${CMAKE_INSTALL_INCLUDEDIR} PATTERN nmpc.hpp EXCLUDE PATTERN fieldbus EXCLUDE)
endif()
install(FILES ${PROJECT_BINARY_DIR}/include/r2r/build_config.hpp DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/r2r)
install(EXPORT r2rTargets NAMESPACE r2r:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/r2r)
file(WRITE ${PROJECT_BINARY_DIR}/r2rConfig.cmake.in [=[
@PACKAGE_INIT@
include(CMakeFindDependencyMacro)
find_dependency(Eigen3 3.3 NO_MODULE)
find_dependency(Threads)
find_dependency(tomlplusplus)
if(@R2R_CUDA_INSTALLED@)
  find_dependency(CUDAToolkit)  # r2r::core (static) links CUDA::cudart_static
endif()
if(@R2R_HAVE_NMPC_INSTALLED@)
  # r2r::nmpc (static) links Ipopt, found as at build time through pkg-config.
  find_dependency(PkgConfig)
  pkg_check_modules(IPOPT REQUIRED IMPORTED_TARGET ipopt)
endif()
include("${CMAKE_CURRENT_LIST_DIR}/r2rTargets.cmake")
]=])
if(TARGET r2r_nmpc)
  set(R2R_HAVE_NMPC_INSTALLED 1)
else()
  set(R2R_HAVE_NMPC_INSTALLED 0)
endif()
if(R2R_CUDA)
  set(R2R_CUDA_INSTALLED 1)
else()
  set(R2R_CUDA_INSTALLED 0)
endif()
configure_package_config_file(${PROJECT_BINARY_DIR}/r2rConfig.cmake.in ${PROJECT_BINARY_DIR}/r2rConfig.cmake
                              INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/r2r)
write_basic_package_version_file(${PROJECT_BINARY_DIR}/r2rConfigVersion.cmake COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/r2rConfig.cmake ${PROJECT_BINARY_DIR}/r2rConfigVersion.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/r2r)
