// The strict YAML file loader shared by every YAML the program reads (configuration,
// scenarios, dataset.yaml): a duplicate key, a second document or an empty file is an
// error naming the file and line, where YAML::LoadFile would accept it.
#include "tissueguard/io/yaml_file.h"

#include <yaml-cpp/anchor.h>
#include <yaml-cpp/eventhandler.h>

#include <cerrno>
#include <cstring>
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
  // An alias used as a key stands for its anchor's text: `*k: 2` after `&k max_steps: 1`
  // gives max_steps twice, which the loader would resolve silently to one of them.
  void OnAlias(const YAML::Mark& mark, YAML::anchor_t anchor) override {
    const auto it = anchored_scalars_.find(anchor);
    if (it != anchored_scalars_.end())
      node(mark, it->second, true);
    else
      node(mark, "", false);
  }
  void OnScalar(const YAML::Mark& mark, const std::string&, YAML::anchor_t anchor,
                const std::string& value) override {
    if (anchor != YAML::NullAnchor) anchored_scalars_[anchor] = value;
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
      // A merge key copies another map's keys in, where a duplicate cannot be seen; the
      // files this program reads have no use for it.
      if (is_scalar && scalar == "<<")
        fail(mark, path(scalar) + ": merge keys ('<<') are not accepted; write the keys out");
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
  std::map<YAML::anchor_t, std::string> anchored_scalars_;
};

[[noreturn]] void syntax_error(const std::string& path, const YAML::ParserException& e) {
  std::ostringstream m;
  m << path << ":" << e.mark.line + 1 << ":" << e.mark.column + 1
    << ": YAML syntax error: " << e.msg;
  throw ConfigError(m.str());
}

}  // namespace

std::string read_yaml_text(const std::string& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec))
    throw ConfigError(path + ": is a directory, not a YAML file");
  // One read into memory: a pipe (`--config <(...)`) or a file that changes underneath gives
  // one text, checked and parsed, never a second read that would come back empty.
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ConfigError(path + ": cannot open file: " + std::strerror(errno));
  std::string text;
  char buf[1 << 16];
  while (in.read(buf, sizeof buf) || in.gcount() > 0) {
    text.append(buf, static_cast<std::size_t>(in.gcount()));
    if (text.size() > kMaxYamlBytes)
      throw ConfigError(path + ": larger than " + std::to_string(kMaxYamlBytes >> 20) +
                        " MiB; not a configuration file");
  }
  if (in.bad()) throw ConfigError(path + ": read error: " + std::strerror(errno));
  return text;
}

YAML::Node parse_yaml_text(const std::string& text, const std::string& path) {
  try {
    StrictChecker check(path);
    std::istringstream events(text);
    YAML::Parser parser(events);
    while (parser.HandleNextDocument(check)) {
    }
    if (check.documents() == 0 || check.top_is_null())
      throw ConfigError(path + ": the file is empty (write {} for all defaults)");
    return YAML::Load(text);
  } catch (const YAML::ParserException& e) {
    syntax_error(path, e);
  } catch (const YAML::Exception& e) {
    throw ConfigError(path + ": " + e.what());
  }
}

YAML::Node load_yaml_file(const std::string& path) {
  return parse_yaml_text(read_yaml_text(path), path);
}

}  // namespace tissueguard::io
