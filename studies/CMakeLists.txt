# Studies: one-off measurements behind a design decision, each a program that prints one JSON
# object (docs/training.md names what each found). Built with the tree, so that they keep
# compiling against the libraries they measure; nothing runs them as a test.

# two_pass: the ensemble's rotation with the translation taken out of its input (the goal
# moved back by the predicted, or the true, translation), beside one pass.
if(TARGET tg_policy AND TARGET tg_io)
  add_executable(two_pass ${CMAKE_CURRENT_SOURCE_DIR}/two_pass.cpp)
  target_link_libraries(two_pass PRIVATE tg_policy tg_io tg_warnings)
endif()

# rotation_visibility: how far the tissue's surface moves when the gripper turns, beside
# when it translates (the floor of what a policy can learn about the rotation).
if(TARGET tg_hw_sim AND TARGET tg_config)
  add_executable(rotation_visibility ${CMAKE_CURRENT_SOURCE_DIR}/rotation_visibility.cpp)
  target_link_libraries(rotation_visibility PRIVATE tg_hw_sim tg_config tg_warnings)
endif()
