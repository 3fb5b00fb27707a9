/* SPDX-License-Identifier: MIT */
/*
 * `omnisim serve --profile cia402` driven by a real CANopen master: python
 * canopen (PyPI, tests/python/requirements.txt) over socketcand TCP,
 * tests/python/cia402_client.py. The same script over vcan0 runs in the VM
 * of the serve suite's socketcan test (tests/python/serve_vcan.sh), so that
 * the VM boots once for every vcan check. And ros2_canopen's configuration:
 * docs/examples/ros2_canopen/bus.yml through Lely's dcfgen (PyPI dcf-tools,
 * in the same venv), what it generates sent to the drives,
 * tests/python/ros2_bus_check.py.
 */
#include <stdio.h>

#include "suites.h"
#include "test_util.h"

START_TEST(test_python_canopen_tcp)
{
    char args[8400];
    snprintf(args, sizeof args, "'%s' '%s' tcp", cli_path(), source_root());
    expect_script_passed(run_venv_python("cia402_client.py", args, 600),
                         "python canopen against serve --profile cia402 over socketcand");
}
END_TEST

START_TEST(test_ros2_canopen_bus)
{
    char args[8400];
    snprintf(args, sizeof args, "'%s' '%s'", cli_path(), source_root());
    expect_script_passed(run_venv_python("ros2_bus_check.py", args, 120),
                         "ros2_canopen's bus.yml through dcfgen against serve --profile cia402");
}
END_TEST

Suite *suite_cia402_python(void)
{
    Suite *s = suite_create("cia402_python");
    TCase *tc = tcase_create("socketcand");
    tcase_add_test(tc, test_python_canopen_tcp);
    tcase_set_timeout(tc, 700);
    suite_add_tcase(s, tc);
    TCase *ros2 = tcase_create("ros2_canopen");
    tcase_add_test(ros2, test_ros2_canopen_bus);
    tcase_set_timeout(ros2, 400);
    suite_add_tcase(s, ros2);
    return s;
}
