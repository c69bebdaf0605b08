# One doctest executable per unit (tests/<unit>_test.cpp), registered with ctest.
# Each area keeps its test list in a fragment tests/<area>.cmake.
add_library(tg_doctest_main STATIC doctest_main.cpp)
target_compile_definitions(tg_doctest_main PUBLIC TG_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_include_directories(tg_doctest_main PUBLIC /usr/include/doctest ${CMAKE_CURRENT_SOURCE_DIR})

# tg_test(<unit> [LABELS l...] LIBS lib...) -> tests/<unit>_test.cpp (its tier label is added
# below, from what it links)
function(tg_test unit)
  cmake_parse_arguments(T "" "TIMEOUT" "LIBS;LABELS" ${ARGN})
  if(NOT EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${unit}_test.cpp)
    message(WARNING "tests/${unit}_test.cpp is missing: test ${unit} not built")
    return()
  endif()
  foreach(lib ${T_LIBS})
    if(lib MATCHES "^tg_" AND NOT TARGET ${lib})
      message(STATUS "test ${unit} left out: ${lib} is not part of this build")
      return()
    endif()
  endforeach()
  add_executable(${unit}_test ${CMAKE_CURRENT_SOURCE_DIR}/${unit}_test.cpp)
  target_link_libraries(${unit}_test PRIVATE tg_doctest_main tg_warnings ${T_LIBS})
  set_target_properties(${unit}_test PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
  add_test(NAME ${unit} COMMAND ${unit}_test WORKING_DIRECTORY ${CMAKE_BINARY_DIR})
  if(NOT T_TIMEOUT)
    set(T_TIMEOUT 300)
  endif()
  set_tests_properties(${unit} PROPERTIES TIMEOUT ${T_TIMEOUT} LABELS "${T_LABELS}"
    ENVIRONMENT "TG_BIN=${CMAKE_BINARY_DIR}/bin/tissueguard;TG_SOURCE_DIR=${PROJECT_SOURCE_DIR}")
endfunction()

file(GLOB TG_TEST_FRAGMENTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cmake)
foreach(fragment ${TG_TEST_FRAGMENTS})
  include(${fragment})
endforeach()

# Every test carries its tier as a ctest label (`ctest -L hw`): the highest tier among the
# libraries its executable links (core < hw < render < ui < app, as in the README), and
# `integration` where it runs the binary (it depends on the tissueguard target). Read from
# the targets once every fragment has added its tests, links and dependencies.
function(tg_tier_of libs out)
  set(tier "")
  foreach(t core hw render ui app)
    foreach(lib ${libs})
      if((t STREQUAL "core" AND lib MATCHES "^tg_(core|io|policy|policy_torch|cloud|loop)$") OR
         (t STREQUAL "hw" AND lib MATCHES "^tg_hw") OR
         (t STREQUAL "render" AND lib STREQUAL "tg_render") OR
         (t STREQUAL "ui" AND lib STREQUAL "tg_ui") OR
         (t STREQUAL "app" AND lib MATCHES "^tg_(config|train|run)$"))
        set(tier ${t})
      endif()
    endforeach()
  endforeach()
  set(${out} ${tier} PARENT_SCOPE)
endfunction()
get_property(TG_TEST_UNITS DIRECTORY PROPERTY TESTS)
foreach(unit ${TG_TEST_UNITS})
  if(NOT TARGET ${unit}_test)
    continue()
  endif()
  get_target_property(libs ${unit}_test LINK_LIBRARIES)
  tg_tier_of("${libs}" tier)
  get_target_property(deps ${unit}_test MANUALLY_ADDED_DEPENDENCIES)
  if(deps AND "tissueguard" IN_LIST deps)
    list(APPEND tier integration)
  elseif(NOT tier)
    message(WARNING "test ${unit} neither links a library of a tier nor runs the binary")
  endif()
  set_property(TEST ${unit} APPEND PROPERTY LABELS ${tier})
endforeach()
