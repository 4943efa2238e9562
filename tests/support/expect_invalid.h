// Bad configuration must throw std::invalid_argument saying what is wrong: the message is checked,
// not only the exception type (a wrong check can throw the right type for the wrong reason).
#pragma once

#include <gtest/gtest.h>

#include <stdexcept>
#include <string>

namespace crest_test {

/// f() throws std::invalid_argument whose message contains `what`.
template <typename F>
void expectInvalid(F f, const std::string& what) {
  try {
    f();
    ADD_FAILURE() << "no exception, expected one naming '" << what << "'";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
  }
}

}  // namespace crest_test
