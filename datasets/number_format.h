// Text <-> number conversions shared by every reader and writer: doubles are
// written in the shortest form that reads back to the same bits, so a
// write -> read round trip is exact.
#ifndef AUVSLAM_DATASETS_NUMBER_FORMAT_H_
#define AUVSLAM_DATASETS_NUMBER_FORMAT_H_

#include <string>
#include <string_view>

namespace auvslam {

std::string FormatDouble(double v);
// Appends FormatDouble(v) to *out (no allocation beyond growth).
void AppendDouble(double v, std::string* out);
// Strict parse of a whole field (optional leading '+', surrounding blanks
// allowed). Returns false for empty or partly numeric text. NaN/inf parse;
// callers reject them with their own message.
bool ParseDouble(std::string_view text, double* v);
// True, with *out = v, if `v` is an integer that an int holds; false for
// any other value (casting it would be undefined behaviour), NaN included.
bool DoubleToInt(double v, int* out);

}  // namespace auvslam

#endif  // AUVSLAM_DATASETS_NUMBER_FORMAT_H_
