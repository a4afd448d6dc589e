#include "backend_registry.hpp"
#include "command.hpp"

#include <stdexcept>

namespace kr210::cli {

std::map<std::string, BackendFactory>& backend_registry() {
  static std::map<std::string, BackendFactory> factories;
  return factories;
}

std::map<std::string, std::function<double()>>& backend_rates() {
  static std::map<std::string, std::function<double()>> rates;
  return rates;
}

double backend_rate_hz(const std::string& name, double fallback) {
  const auto it = backend_rates().find(name);
  return it == backend_rates().end() ? fallback : it->second();
}

std::unique_ptr<hal::HardwareInterface> make_backend(const std::string& name,
                                                     const BackendContext& context) {
  const auto& factories = backend_registry();
  const auto it = factories.find(name);
  if (it == factories.end()) {
    std::string known;
    for (const auto& [key, factory] : factories)
      known += (known.empty() ? "" : ", ") + key;
    throw UsageError("unknown backend '" + name + "'; known backends: " + known);
  }
  return it->second(context);
}

}  // namespace kr210::cli
