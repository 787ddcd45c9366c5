# Study statistics (DESIGN.md "Statistics"): pure computation on Eigen, checked against R.
add_library(fm_algo_stats
  special_functions.cpp
  descriptives.cpp
  correlation.cpp
  ks_test.cpp
  shapiro_wilk.cpp
  icc.cpp
  cfa_syntax.cpp
  cfa_fit.cpp)
target_link_libraries(fm_algo_stats PUBLIC fm_algo_core PRIVATE fm_warnings)
