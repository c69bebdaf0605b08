# tg_hw_sim_dvrk: the simulated world (tg_hw_sim) served on the dVRK's and the RealSense's
# ROS1 topics, so that the dvrk backend (tg_hw_ros1) runs against a tissue that deforms.
# The executable is app/sim_dvrk (tissueguard-sim-dvrk). Built only when both backends are.
add_library(tg_hw_sim_dvrk src/sim_dvrk_node.cpp)
target_include_directories(tg_hw_sim_dvrk PUBLIC include)
target_link_libraries(tg_hw_sim_dvrk PUBLIC tg_hw PRIVATE tg_hw_sim tg_crtk_msgs Threads::Threads
                      tg_warnings)
