#include "khepera/link.hpp"

namespace coverd::khepera {
namespace {

class LinkCategory final : public std::error_category {
 public:
  const char* name() const noexcept override { return "khepera.link"; }
  std::string message(int ev) const override {
    switch (static_cast<LinkError>(ev)) {
      case LinkError::closed:
        return "the link was closed by the other side";
      case LinkError::in_use:
        return "the device is in use by another process";
      case LinkError::not_a_tty:
        return "not a terminal device";
      case LinkError::timeout:
        return "no reply within the deadline";
      case LinkError::down:
        return "the robot link is down";
    }
    return "unknown link error";
  }
};

}  // namespace

const std::error_category& link_category() {
  static const LinkCategory category;
  return category;
}

std::error_code make_error_code(LinkError e) {
  return {static_cast<int>(e), link_category()};
}

}  // namespace coverd::khepera
