#include "backend/backend.h"

namespace auvslam {

BackendRegistry& BackendRegistry::Get() {
  static BackendRegistry registry;
  return registry;
}

bool BackendRegistry::Register(const std::string& name, const std::string& description, BackendFactory f) {
  return entries_.emplace(name, Entry{description, std::move(f)}).second;
}

std::unique_ptr<Backend> BackendRegistry::Create(const std::string& name) const {
  auto it = entries_.find(name);
  if (it == entries_.end()) return nullptr;
  return it->second.factory();
}

std::vector<std::string> BackendRegistry::Names() const {
  std::vector<std::string> names;
  for (const auto& [n, e] : entries_) names.push_back(n);
  return names;
}

std::string BackendRegistry::Description(const std::string& name) const {
  auto it = entries_.find(name);
  return it == entries_.end() ? "" : it->second.description;
}

}  // namespace auvslam
