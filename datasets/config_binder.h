// Binding option structs to YAML: an options struct lists its keys once, in a
// `Bind` template, and the same list reads a strict config (unknown keys are
// errors, see yaml_config.h) and writes the effective config back as YAML.
//
//   struct MissionOptions {
//     double speed_mps = 1.5;  // vehicle speed over ground
//     template <class B> void Bind(B& b) { b.Field("speed_mps", &speed_mps); }
//   };
//   ConfigReader r(yaml_map);  options.Bind(r);  Status s = r.Finish();
//   ConfigWriter w;            options.Bind(w);  std::string text = w.text();
//
// Value checks go in the same list, after the fields they check, as
// `b.Check(ok, "key", "must be > 0")` (also inside a Section: the key is
// then named by its dotted path) and, for a string with a fixed set of
// values, `b.OneOf("key", &value, {"a", "b", "c"})` ("must be a, b or c").
// The reader turns a failed check into "file:line: field 'path.key':
// message"; the writer ignores checks.
#ifndef AUVSLAM_DATASETS_CONFIG_BINDER_H_
#define AUVSLAM_DATASETS_CONFIG_BINDER_H_

#include <Eigen/Core>
#include <algorithm>
#include <functional>
#include <initializer_list>
#include <string>
#include <vector>

#include "datasets/number_format.h"
#include "datasets/yaml_config.h"

namespace auvslam {

// "a, b or c": the allowed values of an enumerated option, for messages.
inline std::string OneOfWording(std::initializer_list<const char*> allowed) {
  std::string s;
  size_t i = 0;
  for (const char* a : allowed) {
    if (i) s += (i + 1 == allowed.size()) ? " or " : ", ";
    s += a;
    ++i;
  }
  return s;
}

class ConfigReader {
 public:
  explicit ConfigReader(const YamlMap& map) : stack_{map} {}

  template <typename T>
  void Field(const char* key, T* value) {
    if (status_.ok()) status_ = stack_.back().Optional(key, value);
  }
  void Section(const char* key, const std::function<void()>& body) {
    if (!status_.ok()) return;
    YamlMap sub;
    bool present = false;
    status_ = stack_.back().OptionalMap(key, &sub, &present);
    if (!status_.ok() || !present) return;
    stack_.push_back(sub);
    body();
    if (status_.ok()) status_ = stack_.back().CheckAllKeysRead();
    stack_.pop_back();
  }
  // A section of sub-sections whose names the options do not know in
  // advance (one per backend, say): `each(name, section)` for every
  // NAME: {...} in file order; a Check on `name` inside `each` names
  // 'key.NAME'. Reading only: each section's owner reads (strictly) and
  // prints it.
  void Sections(
      const char* key,
      const std::function<void(const std::string&, const YamlMap&)>& each) {
    Section(key, [&] {
      const YamlMap sub = stack_.back();  // a copy: `each` may push
      for (const std::string& name : sub.Keys()) {
        YamlMap section;
        if (status_ = sub.GetMap(name, &section); !status_.ok()) return;
        each(name, section);
        if (!status_.ok()) return;
      }
    });
  }
  // A value check after the fields: an error naming `key`'s file, line
  // and path when `ok` is false.
  void Check(bool ok, const char* key, const std::string& message) {
    if (status_.ok() && !ok)
      status_ = Status::InvalidInput(stack_.back().Where(key) + message);
  }
  // A string field whose value must be one of `allowed`.
  void OneOf(const char* key, std::string* value,
             std::initializer_list<const char*> allowed) {
    Field(key, value);
    Check(std::find(allowed.begin(), allowed.end(), *value) != allowed.end(),
          key, "must be " + OneOfWording(allowed));
  }
  // The first error so far (sections check their own unknown keys).
  const Status& status() const { return status_; }
  // Checks for unknown keys at the top level; returns the first error.
  Status Finish() {
    if (status_.ok()) status_ = stack_.front().CheckAllKeysRead();
    return status_;
  }

 private:
  std::vector<YamlMap> stack_;
  Status status_;
};

// `text` escaped for a YAML double-quoted scalar, so that it reads back as
// written: backslash, quote and control characters (a raw newline would be
// folded into a space) become escapes; other bytes stay as they are.
inline std::string EscapeDoubleQuoted(const std::string& text) {
  std::string out;
  for (const char c : text) {
    const unsigned char u = static_cast<unsigned char>(c);
    if (c == '\\' || c == '"') {
      out += '\\';
      out += c;
    } else if (c == '\n') {
      out += "\\n";
    } else if (c == '\t') {
      out += "\\t";
    } else if (u < 0x20 || u == 0x7f) {
      static const char kHex[] = "0123456789abcdef";
      out += "\\x";
      out += kHex[u >> 4];
      out += kHex[u & 15];
    } else {
      out += c;
    }
  }
  return out;
}

class ConfigWriter {
 public:
  // Checks apply to reading only.
  void Check(bool, const char*, const std::string&) {}
  void OneOf(const char* key, const std::string* value,
             std::initializer_list<const char*>) {
    Field(key, value);
  }
  void Field(const char* key, const double* v) { Line(key, FormatDouble(*v)); }
  void Field(const char* key, const int* v) { Line(key, std::to_string(*v)); }
  void Field(const char* key, const int64_t* v) {
    Line(key, std::to_string(*v));
  }
  void Field(const char* key, const bool* v) {
    Line(key, *v ? "true" : "false");
  }
  void Field(const char* key, const std::string* v) {
    Line(key, "\"" + EscapeDoubleQuoted(*v) + "\"");
  }
  void Field(const char* key, const Eigen::Vector3d* v) {
    Line(key, "[" + FormatDouble(v->x()) + ", " + FormatDouble(v->y()) + ", " +
                  FormatDouble(v->z()) + "]");
  }
  void Field(const char* key, const std::vector<double>* v) {
    std::string s = "[";
    for (size_t i = 0; i < v->size(); ++i)
      s += (i ? ", " : "") + FormatDouble((*v)[i]);
    Line(key, s + "]");
  }
  void Section(const char* key, const std::function<void()>& body) {
    text_ += std::string(indent_, ' ') + key + ":\n";
    indent_ += 2;
    body();
    indent_ -= 2;
  }
  const std::string& text() const { return text_; }

 private:
  void Line(const char* key, const std::string& value) {
    text_ += std::string(indent_, ' ') + key + ": " + value + "\n";
  }
  std::string text_;
  int indent_ = 0;
};

// Reads a config section (may be empty: all defaults) into `options`
// strictly (unknown keys, wrong types: errors naming file, line and key).
template <typename Options>
Status LoadOptions(const YamlMap& map, Options* options) {
  ConfigReader reader(map);
  options->Bind(reader);
  return reader.Finish();
}

// Reads `path` (empty: no file, all defaults) into `options` strictly.
template <typename Options>
Status LoadOptions(const std::string& path, Options* options) {
  if (path.empty()) return Status::Ok();
  YamlMap map;
  Status s = YamlMap::LoadFile(path, &map);
  if (!s.ok()) return s;
  return LoadOptions(map, options);
}

template <typename Options>
std::string OptionsToYaml(Options options) {
  ConfigWriter w;
  options.Bind(w);
  return w.text();
}

}  // namespace auvslam

#endif  // AUVSLAM_DATASETS_CONFIG_BINDER_H_
