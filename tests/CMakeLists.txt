# One doctest executable per unit (tests/<unit>_test.cpp), registered with ctest.
# Each area keeps its test list in a fragment tests/<area>.cmake.
add_library(tg_doctest_main STATIC doctest_main.cpp)
target_compile_definitions(tg_doctest_main PUBLIC TG_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_include_directories(tg_doctest_main PUBLIC /usr/include/doctest ${CMAKE_CURRENT_SOURCE_DIR})

# tg_test(<unit> [LABELS l...] LIBS lib...) -> tests/<unit>_test.cpp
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
