// Shared pieces of the fuzz targets in tests/fuzz. Every reader of auvslam
// takes a path, so a target writes the fuzzer's bytes to a file in a
// scratch directory of its own process and reads it back. A target's
// oracle is stricter than "does not crash": a failure must be a Status
// naming the file, and an accepted input must survive the project's own
// writer (written, read again, the same). A broken property aborts
// through Require, which libFuzzer (and the replay driver) report.
#ifndef AUVSLAM_TESTS_FUZZ_FUZZ_INPUT_H_
#define AUVSLAM_TESTS_FUZZ_FUZZ_INPUT_H_

#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include "datasets/status.h"

namespace auvslam::fuzz {

// A directory of this process's own, made on first use under $TMPDIR (or
// /tmp) and emptied by the caller between inputs as it needs.
inline const std::string& ScratchDir() {
  static const std::string dir = [] {
    const char* tmp = std::getenv("TMPDIR");
    const std::filesystem::path p =
        std::filesystem::path(tmp && *tmp ? tmp : "/tmp") /
        ("auvslam-fuzz-" + std::to_string(getpid()));
    std::filesystem::create_directories(p);
    return p.string();
  }();
  return dir;
}

// `dir`/`name` (made if missing) with exactly `size` bytes of `data`.
inline std::string WriteInput(const std::string& dir, const std::string& name,
                              const uint8_t* data, size_t size) {
  std::filesystem::create_directories(dir);
  const std::string path = dir + "/" + name;
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(data),
            static_cast<std::streamsize>(size));
  return path;
}

// `dir`/`name` holding `text` (a writer's output, to be read again).
inline std::string WriteText(const std::string& dir, const std::string& name,
                             const std::string& text) {
  return WriteInput(dir, name, reinterpret_cast<const uint8_t*>(text.data()),
                    text.size());
}

// A fresh, empty sub-directory `name` of the scratch directory.
inline std::string FreshDir(const std::string& name) {
  const std::string dir = ScratchDir() + "/" + name;
  std::error_code ec;
  std::filesystem::remove_all(dir, ec);
  std::filesystem::create_directories(dir);
  return dir;
}

// Aborts with `what` unless `ok`: the finding a fuzzer reports.
inline void Require(bool ok, const std::string& what) {
  if (ok) return;
  std::fprintf(stderr, "fuzz property broken: %s\n", what.c_str());
  std::abort();
}

// A refused input's message names the file it came from (the project's
// rule for bad input: file, line, field).
inline void RequireNamesFile(const Status& s, const std::string& path) {
  if (s.ok()) return;
  Require(s.message().find(std::filesystem::path(path).filename().string()) !=
              std::string::npos,
          "the error does not name " + path + ": " + s.message());
}

// The input written as `file` in a fresh scratch directory `name`, and
// read there by `read(path)` (returning a Status); a refusal must name the
// file. True when the reader accepted the input; *dir is the directory.
template <class Read>
bool ReadInput(const std::string& name, const std::string& file,
               const uint8_t* data, size_t size, Read read, std::string* dir) {
  *dir = FreshDir(name);
  const std::string path = WriteInput(*dir, file, data, size);
  const Status s = read(path);
  RequireNamesFile(s, path);
  return s.ok();
}

// The first byte picks one of `n` variants (a stream kind, a scenario, the
// file of a multi-file log); the rest is the file. Returns false for an
// empty input.
inline bool SplitSelector(const uint8_t** data, size_t* size, int n,
                          int* choice) {
  if (*size == 0) return false;
  *choice = (*data)[0] % n;
  ++*data;
  --*size;
  return true;
}

inline std::string ReadWhole(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

}  // namespace auvslam::fuzz

#endif  // AUVSLAM_TESTS_FUZZ_FUZZ_INPUT_H_
