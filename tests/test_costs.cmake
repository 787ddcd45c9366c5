# The ctest COST of each test: its seconds as measured in each build, so that ctest -j2 starts the
# longest tests first in that build and none of them starts last and runs alone. ctest orders by
# the times of its previous run (Testing/Temporary/CTestCostData.txt) when there is one; a clean
# clone, as CI builds, has none, and then these figures decide. Tests not listed cost 0 (they
# start last; all of them take a few seconds or less).
#
# Measured at the make test rehearsal of 2026-12-23 (machine loaded: another build and a study
# beside it; the ratios, which are what the order needs, hold better than the seconds; the e2e
# suite's two parts from its per-test times). Update
# them when a test's time changes much: `ctest -j2` prints each test's seconds.
#
#  test                          host  ASan  qemu
set(FM_TEST_COSTS
  fm_test_daemon_e2e.replay        45   260     0
  fm_test_daemon_e2e.sensors       25   115     0
  fm_test_ssm                      24   196    60
  daemon.kill_campaign             20   163     0
  fm_test_depth_format             12    98     0
  cli.record_scan                  18    93     0
  cli.landmarks                    10    80     0
  daemon.load_campaign             17    55     0
  cli.reconstruct                   9    50    94
  cli.facemorphctl                  7    33     0
  fm_test_scan                      4    28    61
  cli.simulate                     14    27     0
  fm_test_sim_foreign               3    27     0
  fm_test_sim                       9    20    94
  fm_test_recon                     4    17    51
  fm_test_pose                      6    17    37
  cli.reconstruct_handle            3    15    40   # by hand, 2026-12-23, machine loaded; ASan not measured: cli.pose's ratio
  fm_test_surface                   2    16    36
  cli.pose                          4    16     0
  fm_test_features                  4    14    19
  cli.calibrate                     5     9     0   # by hand, 2026-12-23, machine loaded
  fm_test_calib                     4     8    12   # by hand, 2026-12-23, machine loaded
  cli.features                      3     9    23
  fm_test_store                     3     6    14
  drivers.fakenect_replay           2     6    44
  fm_test_openni2                   3     4     0
  cli.study                         1     4     3
  fm_test_sensor_auto               2     2     0
  fm_test_daemon_board              0     0   110)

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
