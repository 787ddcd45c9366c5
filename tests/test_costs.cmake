# The ctest COST of each test: its seconds as measured in each build, so that ctest -j2 starts the
# longest tests first in that build and none of them starts last and runs alone. ctest orders by
# the times of its previous run (Testing/Temporary/CTestCostData.txt) when there is one; a clean
# clone, as CI builds, has none, and then these figures decide. Tests not listed cost 0 (they
# start last; all of them take a few seconds or less).
#
# Measured 2026-12-24: host and qemu at the 03:15 rehearsal (quiet machine), ASan at 05:20 on
# the build without UBSan's null and alignment checks on the numeric code (CMakeLists.txt; the
# suites that scan and fit ran 1.5-2x faster); fm_test_ssm, cli.landmarks and fm_test_sim_foreign
# at the 09:24 rehearsal (issue 14: more foreign heads, three starts of the fit); fm_test_ssm under
# ASan (SANITIZE_SKIP) and fm_test_sim under qemu (QEMU_SKIP) at the 2026-12-25 01:29 rehearsal.
# Update them when a test's time changes much:
# `ctest -j2` prints each test's seconds.
#
#  test                          host  ASan  qemu
set(FM_TEST_COSTS
  fm_test_daemon_e2e.replay        36   104     0
  fm_test_daemon_e2e.sensors       31   100     0
  fm_test_ssm                      21    10    58
  cli.landmarks                    23   121     0
  daemon.kill_campaign             13    91     0
  cli.record_scan                  20    62     0
  daemon.load_campaign             17    49     0
  cli.reconstruct                   7    42    63
  fm_test_depth_format             11    36     0
  cli.simulate                     14    24     0
  cli.facemorphctl                  6    20     0
  fm_test_scan                      4    16    56
  fm_test_sim_foreign               8    18     0
  fm_test_sim                       5    14    75
  fm_test_pose                      5    12    36
  fm_test_recon                     3    12    53
  cli.pose                          4    12     0
  fm_test_surface                   2    10    40
  fm_test_features                  2     8    19
  fm_test_openni2                   7     8     0
  fm_test_calib                     2     7    12
  cli.reconstruct_handle            2     7    38
  cli.calibrate                     3     7     0
  cli.features                      2     7    22
  fm_test_store                     3     6    15
  drivers.fakenect_replay           2     4    42
  cli.study                         1     3     3
  fm_test_sensor_auto               2     2     0
  fm_test_daemon_board              0     0   104)

# fm_test_costs(): sets COST on those of the listed tests that were added in the calling
# directory (set_tests_properties sees only those), the column of this build.
function(fm_test_costs)
  if(CMAKE_CROSSCOMPILING)
    set(col 3)
  elseif(FM_SANITIZE)
    set(col 2)
  else()
    set(col 1)
  endif()
  list(LENGTH FM_TEST_COSTS n)
  math(EXPR last "${n} - 1")
  foreach(i RANGE 0 ${last} 4)
    list(GET FM_TEST_COSTS ${i} test)
    math(EXPR j "${i} + ${col}")
    list(GET FM_TEST_COSTS ${j} cost)
    if(TEST ${test})
      set_tests_properties(${test} PROPERTIES COST ${cost})
    endif()
  endforeach()
endfunction()
