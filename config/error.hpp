#pragma once
// Errors in input files (world files, configuration). Thrown at start-up and while
// parsing only; what() reads "FILE: KEY: what was expected", ready for a user.

#include <stdexcept>
#include <string>
#include <utility>

namespace coverd::config {

class InputError : public std::runtime_error {
 public:
  InputError(std::string file, std::string key, const std::string& message)
      : std::runtime_error(compose(file, key, message)),
        file_(std::move(file)),
        key_(std::move(key)) {}

  const std::string& file() const { return file_; }
  const std::string& key() const {
    return key_;
  }  // JSON path such as "obstacles[2].rect"; may be empty

 private:
  static std::string compose(const std::string& file, const std::string& key,
                             const std::string& message) {
    std::string s = file.empty() ? std::string("<input>") : file;
    if (!key.empty()) s += ": " + key;
    return s + ": " + message;
  }
  std::string file_;
  std::string key_;
};

}  // namespace coverd::config
