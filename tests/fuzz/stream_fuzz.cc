// Fuzz target: one stream file of dataset format v1 (CSV, TUM or binary,
// StreamReader). The first byte picks the stream kind; the rest is the
// file. The records of an accepted file, written by StreamWriter and read
// again, are written to the same bytes.
#include <memory>
#include <vector>

#include "datasets/manifest.h"
#include "datasets/stream_io.h"
#include "tests/fuzz/fuzz_input.h"

namespace {

using namespace auvslam;

// A manifest with the one stream and the LBL beacons 1..4 (the cross check
// of LBL ranges).
Manifest OneStream(StreamKind kind) {
  Manifest m;
  m.name = "fuzz";
  m.streams.push_back(
      {kind, std::string(StreamName(kind)) + StreamExtension(kind), {}, 1});
  for (int id = 1; id <= 4; ++id)
    m.beacons.push_back({id, Eigen::Vector3d(id, -id, 10)});
  return m;
}

// Reads every record of the stream in `dir`; false with `status` on an
// error.
bool ReadAll(const std::string& dir, const Manifest& m,
             std::vector<Record>* records, Status* status) {
  auto reader = StreamReader::Open(dir, m.streams[0], m, status);
  if (!reader) return false;
  Record r;
  while (reader->Next(&r)) records->push_back(r);
  *status = reader->status();
  return status->ok();
}

// Writes `records` as the stream in `dir`; returns the file's bytes.
std::string WriteAll(const std::string& dir, const Manifest& m,
                     const std::vector<Record>& records) {
  Status s;
  auto writer = StreamWriter::Create(dir, m.streams[0], &s);
  fuzz::Require(writer != nullptr, "cannot create the stream: " + s.message());
  for (const Record& r : records) {
    s = writer->Write(r);
    fuzz::Require(s.ok(), "an accepted record is not written: " + s.message());
  }
  s = writer->Close();
  fuzz::Require(s.ok(), "close: " + s.message());
  return fuzz::ReadWhole(dir + "/" + m.streams[0].file);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  int kind = 0;
  if (!fuzz::SplitSelector(&data, &size, kNumStreamKinds, &kind)) return 0;
  const Manifest m = OneStream(static_cast<StreamKind>(kind));
  const std::string dir = fuzz::FreshDir("stream");
  const std::string path = fuzz::WriteInput(dir, m.streams[0].file, data, size);
  std::vector<Record> records;
  Status s;
  if (!ReadAll(dir, m, &records, &s)) {
    fuzz::RequireNamesFile(s, path);
    return 0;
  }
  const std::string once = WriteAll(fuzz::FreshDir("stream-w1"), m, records);
  const std::string dir2 = fuzz::FreshDir("stream-w2");
  fuzz::WriteText(dir2, m.streams[0].file, once);
  std::vector<Record> again;
  fuzz::Require(ReadAll(dir2, m, &again, &s),
                "the written stream is refused: " + s.message());
  fuzz::Require(again.size() == records.size(), "record count changes");
  fuzz::Require(WriteAll(fuzz::FreshDir("stream-w3"), m, again) == once,
                "the stream changes when written and read again");
  return 0;
}
