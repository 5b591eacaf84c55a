// Reading fixed-layout fields of one record of a binary sonar file (XTF is
// little-endian, GSF big-endian), with the record number and field name for
// error messages: "file: record N (byte B): field 'name': why".
#ifndef AUVSLAM_DATASETS_IMPORTERS_BINARY_RECORD_H_
#define AUVSLAM_DATASETS_IMPORTERS_BINARY_RECORD_H_

#include <cmath>
#include <cstdint>
#include <cstring>
#include <string>
#include <string_view>
#include <type_traits>
#include <utility>

#include "datasets/status.h"

namespace auvslam {

// `bytes` for a message: printable ASCII as it is, other bytes as \xHH.
std::string Printable(std::string_view bytes);

// Reads a whole file into `bytes`; an error names the file.
Status ReadWholeFile(const std::string& path, std::string* bytes);

// A view of one record: `data` holds the record's bytes (from its first
// byte), `record` its 1-based number in the file and `file_offset` where it
// starts. Field offsets are relative to the record's first byte.
class BinaryRecord {
 public:
  BinaryRecord(const std::string& path, long record, long long file_offset,
               std::string_view data, bool big_endian)
      : path_(path),
        record_(record),
        file_offset_(file_offset),
        data_(data),
        big_endian_(big_endian) {}

  size_t size() const { return data_.size(); }
  // The same record read big-endian (a big-endian packet inside a
  // little-endian file).
  BinaryRecord BigEndian() const {
    return BinaryRecord(path_, record_, file_offset_, data_, true);
  }
  long record() const { return record_; }
  // "file: record N (byte B): " and, with a field, "field 'name': ".
  std::string Where() const;
  std::string Where(const std::string& field) const;
  // An InvalidInput status naming the record and `field`.
  Status Error(const std::string& field, const std::string& why) const {
    return Status::InvalidInput(Where(field) + why);
  }

  // Unsigned and signed integers of 1, 2 or 4 bytes and IEEE floats at
  // `offset`; false (and *status set naming `field`) when the record ends
  // before the field does, or a float is not finite.
  template <typename T>
  bool Get(size_t offset, const char* field, T* value, Status* status) const {
    if (offset + sizeof(T) > data_.size()) {
      *status = Error(field,
                      "record ends at byte " + std::to_string(data_.size()) +
                          " before the field (bytes " + std::to_string(offset) +
                          ".." + std::to_string(offset + sizeof(T)) + ")");
      return false;
    }
    unsigned char b[sizeof(T)];
    std::memcpy(b, data_.data() + offset, sizeof(T));
    if (big_endian_)
      for (size_t i = 0; i < sizeof(T) / 2; ++i)
        std::swap(b[i], b[sizeof(T) - 1 - i]);
    std::memcpy(value, b, sizeof(T));
    if constexpr (std::is_floating_point_v<T>) {
      if (!std::isfinite(*value)) {
        *status = Error(field, "not a finite number");
        return false;
      }
    }
    return true;
  }
  // The bytes [offset, offset + n) or false when the record is shorter.
  bool Bytes(size_t offset, size_t n, const char* field, std::string_view* out,
             Status* status) const {
    if (offset + n > data_.size() || offset + n < offset) {
      *status =
          Error(field, "record ends at byte " + std::to_string(data_.size()) +
                           " before the field's " + std::to_string(n) +
                           " bytes at " + std::to_string(offset));
      return false;
    }
    *out = data_.substr(offset, n);
    return true;
  }

 private:
  const std::string& path_;
  long record_;
  long long file_offset_;
  std::string_view data_;
  bool big_endian_;
};

}  // namespace auvslam

#endif  // AUVSLAM_DATASETS_IMPORTERS_BINARY_RECORD_H_
