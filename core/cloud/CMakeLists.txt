# tg_cloud: point-cloud pre-processing with PCL (kept to a few translation units: PCL's
# headers are heavy), cloud files (PCD/PLY), and shape distances.
find_package(PCL 1.10 REQUIRED COMPONENTS common io kdtree search sample_consensus segmentation filters)
add_library(tg_cloud src/preprocess.cpp src/cloud_file.cpp src/goal_file.cpp src/shape_distance.cpp)
target_include_directories(tg_cloud PUBLIC include)
target_include_directories(tg_cloud SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
target_compile_definitions(tg_cloud PRIVATE ${PCL_DEFINITIONS})
target_link_libraries(tg_cloud PUBLIC tg_core PRIVATE tg_warnings ${PCL_LIBRARIES})
