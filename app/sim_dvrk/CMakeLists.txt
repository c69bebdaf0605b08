# tissueguard-sim-dvrk: the simulated dVRK node (hw/sim_dvrk) with the scenario and the sim
# settings read by the strict loaders of app/config.
add_executable(tissueguard-sim-dvrk main.cpp)
target_link_libraries(tissueguard-sim-dvrk PRIVATE tg_hw_sim_dvrk tg_config tg_crtk_msgs
                      tg_warnings)
