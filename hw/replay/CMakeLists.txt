# tg_hw_replay: feeds a recorded episode (episode.jsonl + frames.bin) back as an arm and a
# camera, so that the console and the headless mode show exactly what happened.
add_library(tg_hw_replay src/replay_backend.cpp)
target_include_directories(tg_hw_replay PUBLIC include)
target_link_libraries(tg_hw_replay PUBLIC tg_hw tg_io PRIVATE tg_warnings)
