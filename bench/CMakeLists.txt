# Benchmark programs (each prints one JSON object). `tissueguard bench` runs the policy one.
file(GLOB TG_BENCH_FRAGMENTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cmake)
foreach(fragment ${TG_BENCH_FRAGMENTS})
  include(${fragment})
endforeach()
