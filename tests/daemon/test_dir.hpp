// A folder of the test's own under the system temp dir, removed however the test ends (a failed
// ASSERT returns early): named by prefix, PID and test name, so parallel ctest runs never share.
#pragma once

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <string>
#include <system_error>

namespace hatch::test {

struct TestDir {
    std::filesystem::path dir;
    explicit TestDir(const std::string& prefix) {
        dir = std::filesystem::temp_directory_path() /
              (prefix + std::to_string(::getpid()) + "_" +
               ::testing::UnitTest::GetInstance()->current_test_info()->name());
        std::filesystem::remove_all(dir);
        std::filesystem::create_directories(dir);
    }
    ~TestDir() {
        std::error_code ec;
        std::filesystem::remove_all(dir, ec);
    }
    TestDir(const TestDir&) = delete;
    TestDir& operator=(const TestDir&) = delete;
    std::string File(const std::string& name) const { return (dir / name).string(); }
};

}  // namespace hatch::test
