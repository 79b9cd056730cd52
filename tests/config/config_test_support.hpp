#pragma once

// Shared by the config tests: the error text of a config that must not parse.

#include <gtest/gtest.h>

#include <string>

#include "vvr/config/result.hpp"

namespace vvr::config::testing {

// parse(text) must fail with a usage error; returns its message.
template <typename Parse>
std::string errors_of(Parse parse, const std::string& text) {
    auto result = parse(text);
    EXPECT_FALSE(result.ok()) << "expected an error for " << text;
    if (result.ok()) return {};
    EXPECT_EQ(result.error().kind, ErrorKind::usage);
    return result.error().message;
}

}  // namespace vvr::config::testing
