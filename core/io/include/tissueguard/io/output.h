#pragma once
// The output rule of every subcommand (docs/reliability.md, "Outputs"):
//  - a run's output directory must be absent or empty (but for links to devices): it is
//    never mixed with an older run, nor with a run going on at the same time (a claim locks
//    it for the life of the process);
//  - an existing output file is replaced only when asked (--force);
//  - a name taken from data (a group name) that becomes part of an output path is one plain
//    file name: it never leads out of the output directory;
//  - an output file is written to a temporary beside it and renamed into place only when
//    every byte is written, flushed and synced, so a failed write leaves the old file (or
//    none) and never a half one; devices (/dev/null, /dev/full) are written directly;
//  - no output is ever one of the command's inputs, or a directory holding one;
//  - every write is checked: a failure is an OutputError naming the file and the cause.
#include <cstdio>
#include <string>
#include <vector>

#include "tissueguard/core/error.h"

namespace tissueguard::io {

/// A write failed (full disk, permissions, a file where a directory should be). Names the file.
class OutputError : public Error {
 public:
  using Error::Error;
};

/// An output was refused before anything was written: it would overwrite an earlier result
/// or one of the command's inputs. Names the output, the flag and the conflict.
class OutputConflict : public Error {
 public:
  using Error::Error;
};

/// Refuses `dir` (given with `flag`, e.g. "--out") unless it is absent or an empty
/// directory (links to devices, an output sent to /dev/null or /dev/full on purpose, do not
/// count), or when it is, or holds, one of `inputs`. Creates nothing.
void check_output_dir(const std::string& dir, const std::string& flag,
                      const std::vector<std::string>& inputs = {});

/// Only the first rule of check_output_dir: the directory is not, and holds not, one of
/// `inputs` (for a run that continues a directory of its own kind).
void check_output_dir_inputs(const std::string& dir, const std::string& flag,
                             const std::vector<std::string>& inputs);

/// check_output_dir, then creates the directory and locks it for the rest of the process
/// (flock on the directory itself, so nothing is added to it and a crash frees it). Another
/// process holding the lock is an OutputConflict saying the directory is in use; the
/// emptiness is checked again under the lock, so of two runs given one new directory
/// exactly one gets it.
void claim_output_dir(const std::string& dir, const std::string& flag,
                      const std::vector<std::string>& inputs = {});

/// Creates `dir` and takes the lock of claim_output_dir without the emptiness check (for a
/// run that continues or replaces a directory of its own kind: train --resume, --force).
void lock_output_dir(const std::string& dir, const std::string& flag);

/// Refuses an output file that is a directory or one of `inputs` (the same file, however
/// named), and an existing regular file unless `replace` (the command's --force): a result
/// is never replaced without a word. Devices (/dev/null, /dev/full) are always written.
/// The replacement itself is atomic (OutputFile).
void check_output_file(const std::string& path, const std::string& flag,
                       const std::vector<std::string>& inputs = {}, bool replace = false);

/// Why `name`, taken from data, cannot be one component of an output path (empty when it
/// can): empty, `.` or `..`, a path separator, a control character, or longer than
/// kMaxNameBytes.
std::string unsafe_name_problem(const std::string& name);
inline constexpr std::size_t kMaxNameBytes = 128;

/// True when `a` and `b` name the same file or directory, or `a` lies inside directory `b`.
bool same_or_inside(const std::string& a, const std::string& b);

/// One output file, written whole or not at all (see above). The temporary is created
/// with O_EXCL (mkstemp), so a link planted at its name is never followed; it gets the
/// mode of the file it replaces, else 0644.
class OutputFile {
 public:
  explicit OutputFile(std::string path);
  ~OutputFile();  ///< removes the temporary of an uncommitted file
  OutputFile(const OutputFile&) = delete;
  OutputFile& operator=(const OutputFile&) = delete;

  std::FILE* handle() { return file_; }  ///< for writers that take a FILE* (libpng)
  void write(const std::string& bytes);  ///< checked
  /// Flushes, syncs, closes and renames into place; throws OutputError naming the path.
  void commit();
  const std::string& path() const { return path_; }

 private:
  [[noreturn]] void fail(const std::string& what);
  std::string path_;
  std::string temp_;  ///< empty when writing a device directly
  std::FILE* file_{nullptr};
};

/// `bytes` into `path` through OutputFile.
void write_file(const std::string& path, const std::string& bytes);

/// "crc32 xxxxxxxx" of a regular file's bytes, for a record to say which content ran; ""
/// for an empty path. @throw OutputError naming a file that cannot be read.
std::string file_crc32(const std::string& path);

}  // namespace tissueguard::io
