// The strict YAML file loader shared by every YAML the program reads (configuration,
// scenarios, dataset.yaml): a duplicate key, a second document or an empty file is an
// error naming the file and line, where YAML::LoadFile would accept it.
#include "tissueguard/io/yaml_file.h"

#include <yaml-cpp/anchor.h>
#include <yaml-cpp/eventhandler.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "tissueguard/core/error.h"

namespace tissueguard::io {

namespace {

// Walks the parser's events of one file and refuses what YAML::LoadFile would accept
// silently: a key given twice in one map (the loader keeps one of them), a second document
// (ignored), and a file without content (every setting would keep its default).
class StrictChecker : public YAML::EventHandler {
 public:
  explicit StrictChecker(std::string file) : file_(std::move(file)) {}

  void OnDocumentStart(const YAML::Mark& mark) override {
    if (++documents_ > 1) fail(mark, "a second YAML document ('---'); a file holds one document");
  }
  void OnDocumentEnd() override {}
  void OnNull(const YAML::Mark& mark, YAML::anchor_t) override { node(mark, "~", true); }
  void OnAlias(const YAML::Mark& mark, YAML::anchor_t) override { node(mark, "", false); }
  void OnScalar(const YAML::Mark& mark, const std::string&, YAML::anchor_t,
                const std::string& value) override {
    node(mark, value, true);
  }
  void OnSequenceStart(const YAML::Mark& mark, const std::string&, YAML::anchor_t,
                       YAML::EmitterStyle::value) override {
    node(mark, "", false);
    frames_.push_back(Frame{false, true, {}, {}});
  }
  void OnSequenceEnd() override { frames_.pop_back(); }
  void OnMapStart(const YAML::Mark& mark, const std::string&, YAML::anchor_t,
                  YAML::EmitterStyle::value) override {
    node(mark, "", false);
    frames_.push_back(Frame{true, true, {}, {}});
  }
  void OnMapEnd() override { frames_.pop_back(); }

  int documents() const { return documents_; }
  bool top_is_null() const { return top_null_; }

 private:
  struct Frame {
    bool map;
    bool expect_key;
    std::map<std::string, int> keys;  ///< key -> line (1-based)
    std::string current;              ///< the key whose value is being read
  };

  [[noreturn]] void fail(const YAML::Mark& mark, const std::string& what) const {
    throw ConfigError(file_ + ":" + std::to_string(mark.line + 1) + ": " + what);
  }

  std::string path(const std::string& key) const {
    std::string out;
    for (const auto& f : frames_)
      if (f.map && &f != &frames_.back()) out += f.current + ".";
    return out + key;
  }

  void node(const YAML::Mark& mark, const std::string& scalar, bool is_scalar) {
    if (frames_.empty()) {
      top_null_ = is_scalar && scalar == "~";
      return;
    }
    Frame& f = frames_.back();
    if (!f.map) return;
    if (f.expect_key) {
      f.current = is_scalar ? scalar : "?";
      if (is_scalar) {
        const auto [it, fresh] = f.keys.emplace(scalar, mark.line + 1);
        if (!fresh)
          fail(mark, path(scalar) + ": duplicate key (first given at line " +
                         std::to_string(it->second) + ")");
      }
    }
    f.expect_key = !f.expect_key;
  }

  std::string file_;
  int documents_{0};
  bool top_null_{false};
  std::vector<Frame> frames_;
};

[[noreturn]] void syntax_error(const std::string& path, const YAML::ParserException& e) {
  std::ostringstream m;
  m << path << ":" << e.mark.line + 1 << ":" << e.mark.column + 1
    << ": YAML syntax error: " << e.msg;
  throw ConfigError(m.str());
}

}  // namespace

YAML::Node load_yaml_file(const std::string& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec))
    throw ConfigError(path + ": is a directory, not a YAML file");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ConfigError(path + ": cannot open file");
  try {
    StrictChecker check(path);
    YAML::Parser parser(in);
    while (parser.HandleNextDocument(check)) {
    }
    if (check.documents() == 0 || check.top_is_null())
      throw ConfigError(path + ": the file is empty (write {} for all defaults)");
    return YAML::LoadFile(path);
  } catch (const YAML::ParserException& e) {
    syntax_error(path, e);
  } catch (const YAML::Exception& e) {
    throw ConfigError(path + ": " + e.what());
  }
}

}  // namespace tissueguard::io
