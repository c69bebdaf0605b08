# two_pass: the ensemble's rotation with the translation taken out of its input (the goal
# moved back by the predicted, or the true, translation), beside one pass, as JSON.
if(TARGET tg_policy AND TARGET tg_io)
  add_executable(two_pass ${CMAKE_CURRENT_SOURCE_DIR}/two_pass.cpp)
  target_link_libraries(two_pass PRIVATE tg_policy tg_io tg_warnings)
endif()
