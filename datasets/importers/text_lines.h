// Line-by-line reading of text logs, plain or gzip-compressed (zlib reads
// both transparently), with the line number for error messages.
#ifndef AUVSLAM_DATASETS_IMPORTERS_TEXT_LINES_H_
#define AUVSLAM_DATASETS_IMPORTERS_TEXT_LINES_H_

#include <sys/stat.h>
#include <zlib.h>

#include <algorithm>
#include <string>
#include <string_view>
#include <vector>

#include "datasets/line_source.h"
#include "datasets/number_format.h"
#include "datasets/status.h"

namespace auvslam {

class TextLines {
 public:
  ~TextLines() {
    if (f_) gzclose(f_);
  }
  Status Open(const std::string& path) {
    path_ = path;
    f_ = gzopen(path.c_str(), "rb");
    if (!f_) return Status::InvalidInput(path + ": cannot open file");
    gzbuffer(f_, 1 << 17);
    struct stat st;
    size_bytes_ = stat(path.c_str(), &st) == 0 ? st.st_size : 0;
    return Status::Ok();
  }
  // The fraction of the file (compressed bytes for gzip) read so far, for
  // progress; 0 when the size is unknown.
  double FractionRead() const {
    if (size_bytes_ <= 0) return 0;
    return std::min(1.0, static_cast<double>(gzoffset(f_)) /
                             static_cast<double>(size_bytes_));
  }
  bool Next(std::string* line) {
    line->clear();
    char buf[8192];
    bool any = false;
    while (gzgets(f_, buf, sizeof(buf))) {
      any = true;
      line->append(buf);
      if (!line->empty() && line->back() == '\n') break;
    }
    if (!any) return false;
    while (!line->empty() && (line->back() == '\n' || line->back() == '\r'))
      line->pop_back();
    ++line_no_;
    return true;
  }
  long line_no() const { return line_no_; }
  const std::string& path() const { return path_; }
  std::string Where() const { return auvslam::Where(path_, line_no_); }
  std::string Where(const std::string& field) const {
    return auvslam::Where(path_, line_no_, field);
  }

 private:
  gzFile f_ = nullptr;
  std::string path_;
  long line_no_ = 0;
  long long size_bytes_ = 0;
};

// The blank-separated fields of `s` (datasets/line_source.h's SplitBlanks).
inline std::vector<std::string_view> SplitWhitespace(std::string_view s) {
  std::vector<std::string_view> out;
  SplitBlanks(s, &out);
  return out;
}

// Parses field `k` of `fields` as a finite double; on failure sets *status
// with file:line and the field name.
inline bool FieldDouble(const std::vector<std::string_view>& fields, size_t k,
                        const char* name, const TextLines& src, double* v,
                        Status* status) {
  if (k >= fields.size()) {
    *status = Status::InvalidInput(src.Where(name) + "missing (line has " +
                                   std::to_string(fields.size()) + " fields)");
    return false;
  }
  if (!ParseDouble(fields[k], v) || !std::isfinite(*v)) {
    *status = Status::InvalidInput(src.Where(name) + "not a finite number: '" +
                                   std::string(fields[k]) + "'");
    return false;
  }
  return true;
}

}  // namespace auvslam

#endif  // AUVSLAM_DATASETS_IMPORTERS_TEXT_LINES_H_
