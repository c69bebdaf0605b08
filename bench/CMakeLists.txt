# Benchmark programs, each printing one JSON object (render_bench: render.cmake). The policy's
# benchmark is the `tissueguard bench` subcommand (app/cli/commands/bench.cpp);
# python_deformernet.py is the PyTorch reference its --compare-python runs.
file(GLOB TG_BENCH_FRAGMENTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cmake)
foreach(fragment ${TG_BENCH_FRAGMENTS})
  include(${fragment})
endforeach()
