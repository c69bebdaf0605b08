# libFuzzer targets for the parsers that read files from outside: the config loader, the
# scenario parser, the headless-script parser and the PCD/PLY reading path. Only in a clang
# build with -DTG_FUZZ=ON (`make fuzz` configures build-fuzz that way); the parsers'
# sources are compiled again here with coverage instrumentation, AddressSanitizer and
# UndefinedBehaviorSanitizer, so that the normal libraries stay as they are.
if(TG_FUZZ AND CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  set(TG_FUZZ_DIR ${CMAKE_CURRENT_LIST_DIR})
  set(TG_FUZZ_SAN -fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
  file(GLOB TG_FUZZ_CONFIG_SOURCES ${PROJECT_SOURCE_DIR}/app/config/src/*.cpp)

  add_library(tg_fuzz_config STATIC ${TG_FUZZ_CONFIG_SOURCES})
  target_include_directories(tg_fuzz_config PUBLIC ${PROJECT_SOURCE_DIR}/app/config/include ${PROJECT_SOURCE_DIR}/core/loop/include)
  target_link_libraries(tg_fuzz_config PUBLIC tg_core tg_io tg_hw yaml-cpp)
  target_compile_definitions(tg_fuzz_config PRIVATE TG_SOURCE_DIR_DEFAULT="${PROJECT_SOURCE_DIR}")
  target_compile_options(tg_fuzz_config PRIVATE -fsanitize=fuzzer-no-link ${TG_FUZZ_SAN})

  # One executable per parser: <name> <sources> <libs>.
  function(tg_fuzz_target name)
    cmake_parse_arguments(F "" "" "SOURCES;LIBS;INCLUDES" ${ARGN})
    add_executable(${name} ${TG_FUZZ_DIR}/${name}.cpp ${F_SOURCES})
    target_include_directories(${name} PRIVATE ${TG_FUZZ_DIR} ${F_INCLUDES})
    target_compile_options(${name} PRIVATE -fsanitize=fuzzer ${TG_FUZZ_SAN})
    target_link_options(${name} PRIVATE -fsanitize=fuzzer ${TG_FUZZ_SAN})
    target_link_libraries(${name} PRIVATE ${F_LIBS})
    set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/fuzz)
    set(TG_FUZZ_TARGETS ${TG_FUZZ_TARGETS} ${name} PARENT_SCOPE)
  endfunction()

  tg_fuzz_target(fuzz_config LIBS tg_fuzz_config)
  tg_fuzz_target(fuzz_scenario LIBS tg_fuzz_config)

  # The script loader lives in app/run/src/headless.cpp beside the runner, which needs the whole
  # session (LibTorch, Bullet, PCL). Only the loader is reached from the fuzzer: with
  # function sections, lld's --gc-sections drops the runner, and its references to the
  # session with it (lld reports undefined symbols only in sections that are kept).
  find_package(nlohmann_json 3 REQUIRED)
  tg_fuzz_target(fuzz_headless_script
    SOURCES ${PROJECT_SOURCE_DIR}/app/run/src/headless.cpp
    INCLUDES ${PROJECT_SOURCE_DIR}/app/run/include ${PROJECT_SOURCE_DIR}/ui/include ${PROJECT_SOURCE_DIR}/core/io/include ${PROJECT_SOURCE_DIR}/core/cloud/include
    LIBS tg_fuzz_config nlohmann_json::nlohmann_json)
  target_compile_options(fuzz_headless_script PRIVATE -ffunction-sections -fdata-sections)
  target_link_options(fuzz_headless_script PRIVATE -fuse-ld=lld -Wl,--gc-sections)

  if(TARGET tg_cloud)
    find_package(PCL 1.10 REQUIRED COMPONENTS common io)
    tg_fuzz_target(fuzz_cloud_file
      SOURCES ${PROJECT_SOURCE_DIR}/core/cloud/src/cloud_file.cpp
      INCLUDES ${PROJECT_SOURCE_DIR}/core/cloud/include
      LIBS tg_core ${PCL_LIBRARIES})
    target_include_directories(fuzz_cloud_file SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
    target_compile_definitions(fuzz_cloud_file PRIVATE ${PCL_DEFINITIONS})
  endif()

  # The ensemble's manifest and member files: their reader needs yaml-cpp and tg_io only,
  # not LibTorch.
  tg_fuzz_target(fuzz_model_file
    SOURCES ${PROJECT_SOURCE_DIR}/core/policy/src/model_file.cpp
            ${PROJECT_SOURCE_DIR}/core/policy/src/architecture.cpp
    INCLUDES ${PROJECT_SOURCE_DIR}/core/policy/include
    LIBS tg_io yaml-cpp)

  # A recorded episode as a replay reads it: the record and frame-log readers are compiled
  # here with the backend, so that their branches guide the fuzzer.
  if(TARGET tg_hw_replay)
    tg_fuzz_target(fuzz_replay_record
      SOURCES ${PROJECT_SOURCE_DIR}/hw/replay/src/replay_backend.cpp
              ${PROJECT_SOURCE_DIR}/core/io/src/episode_record.cpp
              ${PROJECT_SOURCE_DIR}/core/io/src/episode_schema.cpp
              ${PROJECT_SOURCE_DIR}/core/io/src/frame_log.cpp
      INCLUDES ${PROJECT_SOURCE_DIR}/hw/replay/include ${PROJECT_SOURCE_DIR}/core/io/include
               ${PROJECT_SOURCE_DIR}/hw/include
      LIBS tg_hw tg_core nlohmann_json::nlohmann_json)
  endif()

  add_custom_target(tg_fuzz_all DEPENDS ${TG_FUZZ_TARGETS})
endif()
