// Private: a validation error that remembers which YAML key it is about, so the loader can add
// that key's line to the message (errors name the key and the line, as hatchd's config does).
#pragma once

#include <stdexcept>
#include <string>

namespace hatch::sim {

class SceneFieldError : public std::invalid_argument {
  public:
    SceneFieldError(std::string field, std::string detail)
        : std::invalid_argument("scene: '" + field + "' " + detail),
          field_(std::move(field)),
          detail_(std::move(detail)) {}
    const std::string& field() const { return field_; }
    const std::string& detail() const { return detail_; }

  private:
    std::string field_;
    std::string detail_;
};

}  // namespace hatch::sim
