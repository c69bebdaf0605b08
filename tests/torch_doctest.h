#pragma once
// LibTorch and doctest in one test: torch's headers bring glog's CHECK macros, and doctest's
// must win. Include this instead of either.
#include <torch/torch.h>
#undef CHECK
#undef CHECK_EQ
#undef CHECK_NE
#undef CHECK_LT
#undef CHECK_LE
#undef CHECK_GT
#undef CHECK_GE
#include <doctest/doctest.h>
