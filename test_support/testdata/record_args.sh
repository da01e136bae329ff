#!/bin/sh
# A stand-in for scripts/netns in hoppy_test_support's unit tests: writes its arguments, one a
# line, to the file named by its second argument (where in_netns puts the test's name).
printf '%s\n' "$@" >"$2"
