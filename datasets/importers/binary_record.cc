#include "datasets/importers/binary_record.h"

#include <fstream>
#include <sstream>

namespace auvslam {

Status ReadWholeFile(const std::string& path, std::string* bytes) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return Status::InvalidInput(path + ": cannot open file");
  std::ostringstream ss;
  ss << in.rdbuf();
  if (in.bad()) return Status::InvalidInput(path + ": read error");
  *bytes = ss.str();
  return Status::Ok();
}

std::string Printable(std::string_view bytes) {
  static const char kHex[] = "0123456789abcdef";
  std::string out;
  for (const char c : bytes) {
    const unsigned char u = static_cast<unsigned char>(c);
    if (u >= 0x20 && u < 0x7f) {
      out += c;
    } else {
      out += "\\x";
      out += kHex[u >> 4];
      out += kHex[u & 15];
    }
  }
  return out;
}

std::string BinaryRecord::Where() const {
  if (record_ == 0) return path_ + ": file header: ";
  return path_ + ": record " + std::to_string(record_) + " (byte " +
         std::to_string(file_offset_) + "): ";
}

std::string BinaryRecord::Where(const std::string& field) const {
  return Where() + "field '" + field + "': ";
}

}  // namespace auvslam
