# hw/ros1: the dVRK backend over ROS1 (CRTK topics, console teleop hand-over, PointCloud2).
# Debian ships ROS1 as plain packages (headers in /usr/include, pkg-config files); catkin is
# not used. Without ROS1 this directory defines nothing and the rest builds without it.
find_package(PkgConfig REQUIRED)
pkg_check_modules(TG_ROS1 IMPORTED_TARGET roscpp geometry_msgs sensor_msgs std_msgs
                  diagnostic_msgs)
find_program(TG_ROS1_PYTHON NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH)
find_file(TG_GENCPP_SCRIPT gen_cpp.py PATHS /usr/lib/gencpp NO_DEFAULT_PATH)
find_file(TG_GENPY_SCRIPT genmsg_py.py PATHS /usr/lib/genpy NO_DEFAULT_PATH)
find_path(TG_GENCPP_TEMPLATES msg.h.template PATHS /usr/share/gencpp NO_DEFAULT_PATH)
find_path(TG_STD_MSGS_MSG_DIR Header.msg PATHS /usr/share/std_msgs/msg NO_DEFAULT_PATH)

if(NOT TG_ROS1_FOUND OR NOT TG_ROS1_PYTHON OR NOT TG_GENCPP_SCRIPT OR NOT TG_GENPY_SCRIPT
   OR NOT TG_GENCPP_TEMPLATES OR NOT TG_STD_MSGS_MSG_DIR)
  message(STATUS "tissueguard: ROS1 not found (need libroscpp-dev, python3-gencpp, python3-genpy, "
                 "ros-std-msgs, lib{geometry,sensor,std,diagnostic}-msgs-dev): no dVRK backend")
  return()
endif()

# crtk_msgs, generated from the .msg definitions under the real package name: ROS1 checks
# type names and md5 sums when a subscriber connects, so these must match the dVRK's.
# C++ headers for the backend and the fake dVRK; Python modules so that `rostopic echo`
# and `rostopic pub` can talk crtk_msgs (put ${TG_CRTK_PYTHONPATH} on PYTHONPATH).
set(TG_CRTK_MSGS OperatingState StringStamped)
set(TG_CRTK_MSG_DIR ${CMAKE_CURRENT_SOURCE_DIR}/msg/crtk_msgs)
set(TG_CRTK_GEN_DIR ${CMAKE_CURRENT_BINARY_DIR}/gen)
set(TG_CRTK_PYTHONPATH ${TG_CRTK_GEN_DIR}/python CACHE INTERNAL "PYTHONPATH for generated crtk_msgs")
set(tg_crtk_outputs)
foreach(m ${TG_CRTK_MSGS})
  set(cpp_out ${TG_CRTK_GEN_DIR}/include/crtk_msgs/${m}.h)
  set(py_out ${TG_CRTK_GEN_DIR}/python/crtk_msgs/msg/_${m}.py)
  add_custom_command(
    OUTPUT ${cpp_out} ${py_out}
    COMMAND ${TG_ROS1_PYTHON} ${TG_GENCPP_SCRIPT} ${TG_CRTK_MSG_DIR}/${m}.msg -p crtk_msgs
            -o ${TG_CRTK_GEN_DIR}/include/crtk_msgs -e ${TG_GENCPP_TEMPLATES}
            -I crtk_msgs:${TG_CRTK_MSG_DIR} -I std_msgs:${TG_STD_MSGS_MSG_DIR}
    COMMAND ${TG_ROS1_PYTHON} ${TG_GENPY_SCRIPT} ${TG_CRTK_MSG_DIR}/${m}.msg -p crtk_msgs
            -o ${TG_CRTK_GEN_DIR}/python/crtk_msgs/msg
            -I crtk_msgs:${TG_CRTK_MSG_DIR} -I std_msgs:${TG_STD_MSGS_MSG_DIR}
    DEPENDS ${TG_CRTK_MSG_DIR}/${m}.msg
    COMMENT "gencpp/genpy crtk_msgs/${m}"
    VERBATIM)
  list(APPEND tg_crtk_outputs ${cpp_out} ${py_out})
endforeach()
set(py_init ${TG_CRTK_GEN_DIR}/python/crtk_msgs/msg/__init__.py)
add_custom_command(
  OUTPUT ${py_init} ${TG_CRTK_GEN_DIR}/python/crtk_msgs/__init__.py
  COMMAND ${TG_ROS1_PYTHON} ${TG_GENPY_SCRIPT} --initpy -p crtk_msgs
          -o ${TG_CRTK_GEN_DIR}/python/crtk_msgs/msg
  COMMAND ${CMAKE_COMMAND} -E touch ${TG_CRTK_GEN_DIR}/python/crtk_msgs/__init__.py
  DEPENDS ${tg_crtk_outputs}
  COMMENT "genpy crtk_msgs/__init__.py"
  VERBATIM)
add_custom_target(tg_crtk_msgs_gen DEPENDS ${tg_crtk_outputs} ${py_init})

add_library(tg_crtk_msgs INTERFACE)
add_dependencies(tg_crtk_msgs tg_crtk_msgs_gen)
target_include_directories(tg_crtk_msgs SYSTEM INTERFACE ${TG_CRTK_GEN_DIR}/include)
target_link_libraries(tg_crtk_msgs INTERFACE PkgConfig::TG_ROS1)

# rosbag: Debian's headers pull pluginlib/class_loader (packaged in their ROS2 form), so
# recording is built only when those headers are all there.
find_path(TG_ROSBAG_INCLUDE rosbag/bag.h)
find_library(TG_ROSBAG_LIB rosbag)
find_library(TG_ROSBAG_STORAGE_LIB rosbag_storage)
find_library(TG_CONSOLE_BRIDGE_LIB console_bridge)
find_path(TG_PLUGINLIB_INCLUDE pluginlib/class_loader.hpp PATHS /usr/include/pluginlib)
find_path(TG_CLASS_LOADER_INCLUDE class_loader/multi_library_class_loader.hpp
          PATHS /usr/include/class_loader)
find_path(TG_RCPPUTILS_INCLUDE rcpputils/shared_library.hpp PATHS /usr/include/rcpputils)
find_path(TG_RCUTILS_INCLUDE rcutils/types.h PATHS /usr/include/rcutils)
find_path(TG_AMENT_INDEX_INCLUDE ament_index_cpp/get_package_prefix.hpp
          PATHS /usr/include/ament_index_cpp)

add_library(tg_hw_ros1
  src/ros_node.cpp
  src/crtk_arm.cpp
  src/point_cloud2_camera.cpp
  src/console_teleop.cpp
  src/bag_recorder.cpp
  src/supervision_publisher.cpp
  src/ros1_backend.cpp)
target_include_directories(tg_hw_ros1 PUBLIC include PRIVATE src)
target_link_libraries(tg_hw_ros1 PUBLIC tg_hw PRIVATE tg_crtk_msgs Threads::Threads tg_warnings)
if(TG_ROSBAG_INCLUDE AND TG_ROSBAG_LIB AND TG_ROSBAG_STORAGE_LIB AND TG_CONSOLE_BRIDGE_LIB
   AND TG_PLUGINLIB_INCLUDE AND TG_CLASS_LOADER_INCLUDE AND TG_RCPPUTILS_INCLUDE
   AND TG_RCUTILS_INCLUDE AND TG_AMENT_INDEX_INCLUDE)
  target_include_directories(tg_hw_ros1 SYSTEM PRIVATE ${TG_PLUGINLIB_INCLUDE}
    ${TG_CLASS_LOADER_INCLUDE} ${TG_RCPPUTILS_INCLUDE} ${TG_RCUTILS_INCLUDE}
    ${TG_AMENT_INDEX_INCLUDE})
  target_link_libraries(tg_hw_ros1 PRIVATE ${TG_ROSBAG_LIB} ${TG_ROSBAG_STORAGE_LIB}
    ${TG_CONSOLE_BRIDGE_LIB})
  target_compile_definitions(tg_hw_ros1 PRIVATE TG_HAVE_ROSBAG=1)
  message(STATUS "tissueguard: dVRK backend over ROS1 with rosbag recording")
else()
  message(STATUS "tissueguard: dVRK backend over ROS1 without rosbag recording "
                 "(install librosbag-dev librcpputils-dev libament-index-cpp-dev)")
endif()
