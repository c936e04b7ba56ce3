# lcm-gen of lcmtypes/*.lcm into the build tree (C++, Python, Java): to be written (issue 5).
