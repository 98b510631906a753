file(GLOB R2R_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
foreach(src ${R2R_BENCH_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE r2r_core benchmark::benchmark benchmark::benchmark_main $<BUILD_INTERFACE:r2r_flags>)
endforeach()
# The scenario reader and the controller factory (bench_io.cpp) need the I/O library and the shipped scenarios.
target_link_libraries(bench_io PRIVATE r2r_io)
target_compile_definitions(bench_io PRIVATE R2R_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
