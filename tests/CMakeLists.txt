find_package(GTest REQUIRED)
find_package(rapidcheck REQUIRED)  # property-based tests (tests/property/)
include(GoogleTest)
file(GLOB_RECURSE R2R_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*/*.cpp)
list(FILTER R2R_TEST_SOURCES EXCLUDE REGEX "/tests/gpu/")  # the gpu-labelled executable below
add_executable(r2r_tests ${R2R_TEST_SOURCES})
target_include_directories(r2r_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR} ${RANDOM123_INCLUDE_DIR}
                           ${PROJECT_SOURCE_DIR}/src/core)  # private headers (test hooks of r2r_core)
target_link_libraries(r2r_tests PRIVATE r2r_study r2r_io GTest::gtest GTest::gtest_main $<BUILD_INTERFACE:r2r_flags>)
target_link_libraries(r2r_tests PRIVATE rapidcheck)
target_link_libraries(r2r_tests PRIVATE r2r_ident)  # identification (issue 21)
target_link_libraries(r2r_tests PRIVATE r2r_fieldbus PkgConfig::MODBUS)  # issue 22 (fieldbus)
if(IPOPT_FOUND)
  target_link_libraries(r2r_tests PRIVATE PkgConfig::IPOPT)
  target_compile_definitions(r2r_tests PRIVATE R2R_HAVE_IPOPT=1)
endif()
if(TARGET r2r_nmpc)
  target_link_libraries(r2r_tests PRIVATE r2r_nmpc)
endif()
target_compile_definitions(r2r_tests PRIVATE
  R2R_SOURCE_DIR="${PROJECT_SOURCE_DIR}" R2R_CLI_PATH="$<TARGET_FILE:r2r>")
add_dependencies(r2r_tests r2r)
# Unity build, one translation unit per test folder (tests/mppi/, tests/io/, ...): the folder's files
# share one parse of GoogleTest, Eigen and the project's headers and one instantiation of their
# templates, which is most of a test file's compile time (about 3x less under the sanitizers; the
# cold build of scripts/test.sh). A helper in a test file's anonymous namespace must therefore have a
# name no other file of its folder uses (or live in a shared header). R2R_UNITY=OFF compiles each
# file alone.
if(R2R_UNITY)
  set_target_properties(r2r_tests PROPERTIES UNITY_BUILD ON UNITY_BUILD_MODE GROUP)
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
    # A test fixture in a file's anonymous namespace, seen from the folder's unity file: GCC takes the
    # included test file for a header and warns that the TEST_F class (global) derives from it.
    target_compile_options(r2r_tests PRIVATE -Wno-subobject-linkage)
  endif()
  foreach(src IN LISTS R2R_TEST_SOURCES)
    get_filename_component(folder ${src} DIRECTORY)
    get_filename_component(folder ${folder} NAME)
    set_source_files_properties(${src} TARGET_DIRECTORY r2r_tests PROPERTIES UNITY_GROUP ${folder})
  endforeach()
endif()
# A precompiled header of what every test includes (GoogleTest, Eigen): each test TU skips parsing
# them (the cold build of scripts/test.sh). Off by default under a compiler launcher: ccache does not
# cache compilations that use a PCH unless its sloppiness settings allow it, and cached objects are
# faster than a PCH.
if(CMAKE_CXX_COMPILER_LAUNCHER)
  set(R2R_TEST_PCH_DEFAULT OFF)
else()
  set(R2R_TEST_PCH_DEFAULT ON)
endif()
option(R2R_TEST_PCH "Precompiled header (gtest, Eigen) for r2r_tests" ${R2R_TEST_PCH_DEFAULT})
if(R2R_TEST_PCH)
  target_precompile_headers(r2r_tests PRIVATE <gtest/gtest.h> <Eigen/Dense> <string> <vector>)
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
    # With the standard headers from a PCH, GCC 12 reports its -Wstringop-overflow and -Warray-bounds
    # false positives inside std::string (char_traits::copy, like the -Wrestrict one of r2r_flags).
    target_compile_options(r2r_tests PRIVATE -Wno-stringop-overflow -Wno-array-bounds)
  endif()
endif()
gtest_discover_tests(r2r_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
# The MPPI tests once more on the portable CPU path where the AVX-512 path is built (the default
# runs above are auto's path): ctest names "portable:<test>", label mppi_portable. isa = auto
# resolves to R2R_TEST_MPPI_ISA in the test binary (tests/mppi/isa_environment.cpp); the tests that
# pin the avx512 golden values skip there.
if(R2R_MPPI_BACKEND_RESOLVED STREQUAL "avx512")
  # Not FieldbusLockstep.* (its MPPI run over Modbus tests the transport, which has no ISA path; the
# slowest test under the sanitizers).
set(R2R_MPPI_TEST_FILTER "*Mppi*:DriveAware.*:LimitsBothSides.*:CostTerms.*:ThreadPool.*:EffectsConfig.*:EffectsKind.*-FieldbusLockstep.*")
  gtest_discover_tests(r2r_tests TEST_PREFIX "portable:" TEST_FILTER "${R2R_MPPI_TEST_FILTER}" DISCOVERY_TIMEOUT 60
                       PROPERTIES TIMEOUT 600 LABELS mppi_portable ENVIRONMENT R2R_TEST_MPPI_ISA=portable)
endif()
# The umbrella headers list every public header (tests/umbrella_headers.sh).
add_test(NAME UmbrellaHeaders.ListEveryPublicHeader COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/umbrella_headers.sh)
# The MPPI phase files have no #if on the ISA; each CPU backend folder fills its kernel table.
add_test(NAME MppiBackendLayout.PhaseFilesHaveNoIsaIfs COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/mppi_backend_layout.sh)
# issue 22 (fieldbus): the soak run (minutes) under its own label, excluded by the test presets.
add_test(NAME FieldbusSoak.Labelled COMMAND r2r_tests --gtest_filter=FieldbusSoak.*)
set_tests_properties(FieldbusSoak.Labelled PROPERTIES LABELS soak ENVIRONMENT R2R_SOAK=1 TIMEOUT 600)

# ---- CUDA backend (issue 23): the kernels end to end, ctest label `gpu`. Built with R2R_CUDA;
# every test skips with the driver's reason where no CUDA device is usable (scripts/gpu_check.sh).
if(R2R_CUDA)
  file(GLOB R2R_GPU_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/gpu/*.cpp)
  add_executable(r2r_gpu_tests ${R2R_GPU_TEST_SOURCES})
  target_link_libraries(r2r_gpu_tests PRIVATE r2r_core GTest::gtest GTest::gtest_main $<BUILD_INTERFACE:r2r_flags>)
  gtest_discover_tests(r2r_gpu_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600 LABELS gpu)
endif()
