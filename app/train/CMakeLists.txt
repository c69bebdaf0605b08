# tg_train: training and validating DeformerNet ensembles (tissueguard train, validate, and
# the bench's training throughput). It reads datasets through tg_io and differentiates the
# network through tg_policy's torch-level API; nothing in core depends on it.
if(NOT TARGET tg_policy)
  return()
endif()
find_package(Torch REQUIRED)  # its imported targets are scoped to the directory that finds it
find_package(OpenMP REQUIRED)
add_library(tg_train src/trainer.cpp src/spread.cpp)
target_include_directories(tg_train PUBLIC include)
target_link_libraries(tg_train PUBLIC tg_policy tg_io PRIVATE tg_policy_torch tg_warnings Threads::Threads OpenMP::OpenMP_CXX)
