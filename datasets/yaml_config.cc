#include "datasets/yaml_config.h"

#include <cmath>
#include <fstream>
#include <sstream>

#include "datasets/number_format.h"

namespace auvslam {
namespace {

int NodeLine(const YAML::Node& n) {
  return n.Mark().line >= 0 ? n.Mark().line + 1 : 0;
}

}  // namespace

Status YamlMap::LoadString(const std::string& text, const std::string& name,
                           YamlMap* out) {
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    return Status::InvalidInput(name + ":" + std::to_string(e.mark.line + 1) +
                                ": YAML syntax error: " + e.msg);
  }
  if (!root || root.IsNull()) root = YAML::Node(YAML::NodeType::Map);
  return FromNode(root, name, "", out);
}

Status YamlMap::LoadFile(const std::string& path, YamlMap* out) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return Status::InvalidInput(path + ": cannot open file");
  std::stringstream ss;
  ss << in.rdbuf();
  return LoadString(ss.str(), path, out);
}

Status YamlMap::FromNode(const YAML::Node& node, const std::string& file,
                         const std::string& path, YamlMap* out) {
  if (!node.IsMap()) {
    return Status::InvalidInput(
        auvslam::Where(file, NodeLine(node)) +
        (path.empty() ? std::string("top level") : "field '" + path + "'") +
        ": expected a mapping of key: value");
  }
  YamlMap m;
  m.node_ = node;
  m.file_ = std::make_shared<const std::string>(file);
  m.path_ = path;
  m.line_ = NodeLine(node);
  // Duplicate keys: yaml-cpp keeps both; reject them.
  std::set<std::string> seen;
  for (const auto& kv : node) {
    // A key must be a scalar (`[a, b]: 1` or `? {a: 1}` has no name).
    if (!kv.first.IsScalar())
      return Status::InvalidInput(
          auvslam::Where(file, NodeLine(kv.first)) +
          (path.empty() ? std::string("top level") : "field '" + path + "'") +
          ": a key must be a plain name, not a list or a mapping");
    const std::string k = kv.first.as<std::string>();
    if (!seen.insert(k).second) {
      return Status::InvalidInput(
          auvslam::Where(file, NodeLine(kv.first), m.PathOf(k)) +
          "duplicate key");
    }
  }
  *out = std::move(m);
  return Status::Ok();
}

bool YamlMap::Has(const std::string& key) const {
  if (!node_) return false;
  for (const auto& kv : node_)
    if (kv.first.as<std::string>() == key) return true;
  return false;
}

std::vector<std::string> YamlMap::Keys() const {
  std::vector<std::string> keys;
  if (!node_) return keys;
  for (const auto& kv : node_) keys.push_back(kv.first.as<std::string>());
  return keys;
}

int YamlMap::LineOf(const std::string& key) const {
  if (node_)
    for (const auto& kv : node_)
      if (kv.first.as<std::string>() == key) return NodeLine(kv.first);
  return line_;
}

std::string YamlMap::PathOf(const std::string& key) const {
  return path_.empty() ? key : path_ + "." + key;
}

std::string YamlMap::Where(const std::string& key) const {
  return auvslam::Where(*file_, LineOf(key), PathOf(key));
}

Status YamlMap::Scalar(const std::string& key, YAML::Node* node) const {
  if (!Has(key)) {
    return Status::InvalidInput(auvslam::Where(*file_, line_, PathOf(key)) +
                                "required key is missing");
  }
  read_->insert(key);
  *node = node_[key];
  if (!node->IsScalar())
    return Status::InvalidInput(Where(key) + "expected a single value");
  return Status::Ok();
}

Status YamlMap::Get(const std::string& key, double* out) const {
  YAML::Node n;
  Status s = Scalar(key, &n);
  if (!s.ok()) return s;
  double v;
  if (!ParseDouble(n.Scalar(), &v)) {
    return Status::InvalidInput(Where(key) + "not a number: '" + n.Scalar() +
                                "'");
  }
  if (!std::isfinite(v))
    return Status::InvalidInput(Where(key) + "must be finite");
  *out = v;
  return Status::Ok();
}

Status YamlMap::Get(const std::string& key, int64_t* out) const {
  double v;
  Status s = Get(key, &v);
  if (!s.ok()) return s;
  if (v != std::floor(v) || std::abs(v) > 9.0e15) {
    return Status::InvalidInput(Where(key) + "expected an integer");
  }
  *out = static_cast<int64_t>(v);
  return Status::Ok();
}

Status YamlMap::Get(const std::string& key, int* out) const {
  int64_t v;
  Status s = Get(key, &v);
  if (!s.ok()) return s;
  if (v < -2147483647LL || v > 2147483647LL) {
    return Status::InvalidInput(Where(key) + "integer out of range");
  }
  *out = static_cast<int>(v);
  return Status::Ok();
}

Status YamlMap::Get(const std::string& key, bool* out) const {
  YAML::Node n;
  Status s = Scalar(key, &n);
  if (!s.ok()) return s;
  const std::string& v = n.Scalar();
  if (v == "true" || v == "True" || v == "yes" || v == "on") {
    *out = true;
  } else if (v == "false" || v == "False" || v == "no" || v == "off") {
    *out = false;
  } else {
    return Status::InvalidInput(Where(key) + "expected true or false, got '" +
                                v + "'");
  }
  return Status::Ok();
}

Status YamlMap::Get(const std::string& key, std::string* out) const {
  YAML::Node n;
  Status s = Scalar(key, &n);
  if (!s.ok()) return s;
  *out = n.Scalar();
  return Status::Ok();
}

Status YamlMap::Get(const std::string& key, std::vector<double>* out) const {
  if (!Has(key)) {
    return Status::InvalidInput(auvslam::Where(*file_, line_, PathOf(key)) +
                                "required key is missing");
  }
  read_->insert(key);
  const YAML::Node n = node_[key];
  if (!n.IsSequence())
    return Status::InvalidInput(Where(key) + "expected a list [a, b, ...]");
  std::vector<double> v;
  for (const auto& item : n) {
    double d;
    if (!item.IsScalar() || !ParseDouble(item.Scalar(), &d) ||
        !std::isfinite(d)) {
      return Status::InvalidInput(Where(key) +
                                  "list element is not a finite number");
    }
    v.push_back(d);
  }
  *out = std::move(v);
  return Status::Ok();
}

Status YamlMap::Get(const std::string& key,
                    std::vector<std::string>* out) const {
  if (!Has(key)) {
    return Status::InvalidInput(auvslam::Where(*file_, line_, PathOf(key)) +
                                "required key is missing");
  }
  read_->insert(key);
  const YAML::Node n = node_[key];
  if (n.IsScalar()) {
    *out = {n.Scalar()};
    return Status::Ok();
  }
  if (!n.IsSequence())
    return Status::InvalidInput(Where(key) + "expected a list [a, b, ...]");
  std::vector<std::string> v;
  for (const auto& item : n) {
    if (!item.IsScalar())
      return Status::InvalidInput(Where(key) + "list elements must be values");
    v.push_back(item.Scalar());
  }
  *out = std::move(v);
  return Status::Ok();
}

Status YamlMap::Get(const std::string& key, Eigen::Vector3d* out) const {
  std::vector<double> v;
  Status s = Get(key, &v);
  if (!s.ok()) return s;
  if (v.size() != 3)
    return Status::InvalidInput(Where(key) + "expected 3 numbers");
  *out = Eigen::Vector3d(v[0], v[1], v[2]);
  return Status::Ok();
}

Status YamlMap::GetMap(const std::string& key, YamlMap* out) const {
  if (!Has(key)) {
    return Status::InvalidInput(auvslam::Where(*file_, line_, PathOf(key)) +
                                "required section is missing");
  }
  read_->insert(key);
  return FromNode(node_[key], *file_, PathOf(key), out);
}

Status YamlMap::OptionalMap(const std::string& key, YamlMap* out,
                            bool* present) const {
  *present = Has(key);
  if (!*present) return Status::Ok();
  return GetMap(key, out);
}

Status YamlMap::GetMapList(const std::string& key,
                           std::vector<YamlMap>* out) const {
  if (!Has(key)) {
    return Status::InvalidInput(auvslam::Where(*file_, line_, PathOf(key)) +
                                "required list is missing");
  }
  read_->insert(key);
  const YAML::Node n = node_[key];
  if (!n.IsSequence())
    return Status::InvalidInput(Where(key) + "expected a list");
  out->clear();
  int i = 0;
  for (const auto& item : n) {
    YamlMap m;
    Status s = FromNode(item, *file_,
                        PathOf(key) + "[" + std::to_string(i++) + "]", &m);
    if (!s.ok()) return s;
    out->push_back(std::move(m));
  }
  return Status::Ok();
}

Status YamlMap::CheckAllKeysRead() const {
  for (const std::string& k : Keys()) {
    if (!read_->count(k)) return Status::InvalidInput(Where(k) + "unknown key");
  }
  return Status::Ok();
}

}  // namespace auvslam
