// A fresh directory under the system's temp directory, removed with its
// contents when the object goes away (the server library tests').
#ifndef JOINTLIMITS_TESTS_SERVER_TEMP_DIR_H_
#define JOINTLIMITS_TESTS_SERVER_TEMP_DIR_H_

#include <stdlib.h>

#include <filesystem>
#include <string>

namespace jointlimits::server::testing {

class TempDir {
 public:
  TempDir() {
    std::string pattern =
        (std::filesystem::temp_directory_path() / "jointlimits-test-XXXXXX")
            .string();
    path_ = ::mkdtemp(pattern.data());
  }
  ~TempDir() { std::filesystem::remove_all(path_); }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  const std::filesystem::path& path() const { return path_; }

 private:
  std::filesystem::path path_;
};

}  // namespace jointlimits::server::testing

#endif  // JOINTLIMITS_TESTS_SERVER_TEMP_DIR_H_
