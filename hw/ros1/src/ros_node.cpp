#include "ros_node.h"

#include <chrono>
#include <cstdlib>
#include <thread>

#include "tissueguard/core/error.h"

namespace tissueguard::hw::ros1 {

namespace {
std::mutex g_mutex;
std::shared_ptr<RosNode> g_node;  // kept for the life of the process (roscpp cannot re-init)

// Runs before roscpp's own statics are destroyed (it is registered after they exist), so the
// node handle goes while roscpp can still unregister it. Left to static destruction, it went
// after them: a use-after-free at exit that AddressSanitizer found.
void release_at_exit() {
  std::lock_guard<std::mutex> lock(g_mutex);
  g_node.reset();
  if (ros::isStarted()) ros::shutdown();
}
}  // namespace

std::shared_ptr<RosNode> RosNode::acquire(const std::string& master_uri,
                                          const std::string& node_name,
                                          double connect_timeout_s) {
  std::lock_guard<std::mutex> lock(g_mutex);
  std::string uri = master_uri;
  if (uri.empty()) {
    const char* env = std::getenv("ROS_MASTER_URI");
    if (env == nullptr || *env == '\0') {
      throw HardwareError("ros.master_uri is empty and ROS_MASTER_URI is not set");
    }
    uri = env;
  }
  if (g_node) {
    if (g_node->master_uri_ != uri) {
      throw HardwareError("ROS1 node already connected to " + g_node->master_uri_ +
                          "; cannot also use ros.master_uri " + uri +
                          " (roscpp allows one master per process)");
    }
    return g_node;
  }

  ros::M_string remappings;
  remappings["__master"] = uri;
  // No SIGINT handler: the console owns signals. Anonymous: several tools may run at once.
  ros::init(remappings, node_name,
            ros::init_options::NoSigintHandler | ros::init_options::AnonymousName |
                ros::init_options::NoRosout);
  // Bound every master call: without this roscpp retries registration forever.
  ros::master::setRetryTimeout(ros::WallDuration(connect_timeout_s));
  const auto deadline = std::chrono::steady_clock::now() +
                        std::chrono::duration<double>(connect_timeout_s);
  while (!ros::master::check()) {
    if (std::chrono::steady_clock::now() > deadline) {
      throw HardwareError("ROS master " + uri + " not reachable within " +
                          std::to_string(connect_timeout_s) + " s (ros.connect_timeout_s)");
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }

  std::shared_ptr<RosNode> node(new RosNode());
  node->master_uri_ = uri;
  node->nh_ = std::make_unique<ros::NodeHandle>();
  node->epoch_ = ros::Time::now();
  // Two threads: a slow callback (a large point cloud) must not delay the arm's state.
  node->spinner_ = std::make_unique<ros::AsyncSpinner>(2);
  node->spinner_->start();
  g_node = node;
  static const bool registered = std::atexit(release_at_exit) == 0;
  (void)registered;
  return node;
}

RosNode::~RosNode() {
  if (spinner_) spinner_->stop();
}

}  // namespace tissueguard::hw::ros1
