#include "tissueguard/io/output.h"

#include "tissueguard/io/dataset.h"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <mutex>

namespace tissueguard::io {

namespace fs = std::filesystem;

namespace {

fs::path canonical_or_lexical(const std::string& p) {
  std::error_code ec;
  fs::path c = fs::weakly_canonical(fs::absolute(p, ec), ec);
  return ec ? fs::absolute(p).lexically_normal() : c;
}

std::string errno_text() { return std::strerror(errno); }

// The directories this process has locked, by canonical path: a second claim in the same
// process (a test, a command claiming twice) is not "in use by another run".
std::mutex g_locks_mutex;
std::map<std::string, int> g_locks;

// Locks `dir` (which exists) for the rest of the process; false when another process holds it.
bool lock_dir(const std::string& dir) {
  const std::string key = canonical_or_lexical(dir).string();
  std::lock_guard<std::mutex> guard(g_locks_mutex);
  if (g_locks.count(key)) return true;
  const int fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) throw OutputError(dir + ": cannot open the directory to lock it: " + errno_text());
  if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
    const int e = errno;
    ::close(fd);
    if (e == EWOULDBLOCK) return false;
    throw OutputError(dir + ": cannot lock the directory: " + std::strerror(e));
  }
  g_locks[key] = fd;  // held (never closed) until the process ends
  return true;
}

void create_and_lock(const std::string& dir, const std::string& flag) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) throw OutputError(dir + ": cannot create the directory: " + ec.message());
  if (!lock_dir(dir))
    throw OutputConflict(dir + ": " + flag +
                         " is in use by another running tissueguard; wait for it or choose "
                         "another directory");
}

}  // namespace

std::string unsafe_name_problem(const std::string& name) {
  if (name.empty()) return "is empty";
  if (name == "." || name == "..") return "'" + name + "' names a directory, not a file";
  if (name.size() > kMaxNameBytes)
    return "is " + std::to_string(name.size()) + " bytes long (at most " +
           std::to_string(kMaxNameBytes) + ")";
  for (const char c : name) {
    const auto u = static_cast<unsigned char>(c);
    if (c == '/' || c == '\\') return "'" + name + "' holds a path separator";
    if (u < 0x20 || u == 0x7f) return "holds a control character";
  }
  return "";
}

bool same_or_inside(const std::string& a, const std::string& b) {
  if (a.empty() || b.empty()) return false;
  std::error_code ec;
  if (fs::exists(a, ec) && fs::exists(b, ec) && fs::equivalent(a, b, ec)) return true;
  const fs::path pa = canonical_or_lexical(a), pb = canonical_or_lexical(b);
  auto ia = pa.begin();
  for (auto ib = pb.begin(); ib != pb.end(); ++ib, ++ia) {
    if (ib->empty() && std::next(ib) == pb.end()) break;  // a trailing '/'
    if (ia == pa.end() || *ia != *ib) return false;
  }
  return true;
}

void check_output_dir_inputs(const std::string& dir, const std::string& flag,
                             const std::vector<std::string>& inputs) {
  if (dir.empty()) throw OutputConflict(flag + ": empty directory name");
  for (const auto& in : inputs)
    if (same_or_inside(in, dir))
      throw OutputConflict(dir + ": " + flag + " would write over an input of this command (" + in +
                           "); choose another directory");
}

void check_output_dir(const std::string& dir, const std::string& flag,
                      const std::vector<std::string>& inputs) {
  check_output_dir_inputs(dir, flag, inputs);
  std::error_code ec;
  const auto st = fs::status(dir, ec);
  if (fs::exists(st)) {
    if (!fs::is_directory(st))
      throw OutputConflict(dir + ": " + flag + " names a file, not a directory");
    for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec))
      // Links to devices (an output sent to /dev/null or /dev/full on purpose) hold no result.
      if (!(it->is_symlink(ec) && fs::is_character_file(it->path(), ec)))
        throw OutputConflict(
            dir + ": " + flag +
            " is not empty (an earlier run?); choose a new directory or remove it");
    if (ec) throw OutputError(dir + ": cannot read the directory: " + ec.message());
  }
}

void claim_output_dir(const std::string& dir, const std::string& flag,
                      const std::vector<std::string>& inputs) {
  check_output_dir(dir, flag, inputs);
  create_and_lock(dir, flag);
  // Again under the lock: a run that held it and has finished has filled the directory.
  check_output_dir(dir, flag, inputs);
}

void lock_output_dir(const std::string& dir, const std::string& flag) {
  if (dir.empty()) throw OutputConflict(flag + ": empty directory name");
  create_and_lock(dir, flag);
}

void check_output_file(const std::string& path, const std::string& flag,
                       const std::vector<std::string>& inputs, bool replace) {
  if (path.empty()) throw OutputConflict(flag + ": empty file name");
  std::error_code ec;
  if (fs::is_directory(path, ec))
    throw OutputConflict(path + ": " + flag + " names a directory, not a file");
  for (const auto& in : inputs)
    if (same_or_inside(path, in))
      throw OutputConflict(path + ": " + flag + " would write over an input of this command (" +
                           in + ")");
  if (!replace && fs::is_regular_file(path, ec))
    throw OutputConflict(path + ": " + flag +
                         " exists (an earlier result?); give --force to replace it, or choose "
                         "another file");
}

OutputFile::OutputFile(std::string path) : path_(std::move(path)) {
  std::error_code ec;
  const auto st = fs::status(path_, ec);
  if (fs::exists(st) && fs::is_directory(st))
    throw OutputError(path_ + ": is a directory, not a file");
  if (fs::exists(st) && !fs::is_regular_file(st)) {
    file_ = std::fopen(path_.c_str(), "wb");  // a device or a pipe: no rename possible
  } else {
    const fs::path p(path_);
    // A fresh name made with O_EXCL: nothing planted at a predictable name is followed.
    std::string name = (p.parent_path() / ("." + p.filename().string() + ".tmp-XXXXXX")).string();
    const int fd = ::mkstemp(name.data());
    if (fd < 0) throw OutputError(path_ + ": cannot open for writing: " + errno_text());
    temp_ = name;
    struct stat old {};
    const mode_t mode = ::stat(path_.c_str(), &old) == 0 ? (old.st_mode & 07777) : 0644;
    if (::fchmod(fd, mode) != 0 || !(file_ = ::fdopen(fd, "wb"))) {
      const std::string why = errno_text();
      ::close(fd);
      std::remove(temp_.c_str());
      temp_.clear();
      throw OutputError(path_ + ": cannot open for writing: " + why);
    }
  }
  if (!file_) {
    const std::string why = errno_text();
    temp_.clear();
    throw OutputError(path_ + ": cannot open for writing: " + why);
  }
}

OutputFile::~OutputFile() {
  if (file_) std::fclose(file_);
  if (!temp_.empty()) std::remove(temp_.c_str());
}

void OutputFile::fail(const std::string& what) {
  const std::string why = errno_text();
  if (file_) std::fclose(file_);
  file_ = nullptr;
  if (!temp_.empty()) std::remove(temp_.c_str());
  temp_.clear();
  throw OutputError(path_ + ": " + what + ": " + why);
}

void OutputFile::write(const std::string& bytes) {
  if (!file_) throw OutputError(path_ + ": write after commit");
  if (std::fwrite(bytes.data(), 1, bytes.size(), file_) != bytes.size()) fail("write failed");
}

void OutputFile::commit() {
  if (!file_) throw OutputError(path_ + ": committed twice");
  if (std::fflush(file_) != 0 || std::ferror(file_)) fail("write failed");
  if (!temp_.empty() && ::fsync(fileno(file_)) != 0) fail("sync failed");
  const int rc = std::fclose(file_);
  file_ = nullptr;
  if (rc != 0) fail("write failed");
  if (temp_.empty()) return;
  if (std::rename(temp_.c_str(), path_.c_str()) != 0)
    fail("cannot rename the temporary into place");
  temp_.clear();
}

void write_file(const std::string& path, const std::string& bytes) {
  OutputFile f(path);
  f.write(bytes);
  f.commit();
}

std::string file_crc32(const std::string& path) {
  if (path.empty()) return "";
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) return "";  // a pipe was read once, at load
  std::ifstream in(path, std::ios::binary);
  if (!in) throw OutputError(path + ": cannot read it to record its content: " + errno_text());
  const std::string bytes((std::istreambuf_iterator<char>(in)), {});
  char hex[16];
  std::snprintf(hex, sizeof hex, "%08x",
                record_crc32(reinterpret_cast<const unsigned char*>(bytes.data()), bytes.size()));
  return std::string("crc32 ") + hex;
}

}  // namespace tissueguard::io
