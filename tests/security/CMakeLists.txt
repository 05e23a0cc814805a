# DDS-Security from the composition (issue 14): keystore steps and checks, participants with identities.
# DDS domains 160..164 (tests/README.md).
if(NOT TARGET pbd::runtime)
  return()
endif()
pbd_add_gtest(security_tests
  SOURCES test_security.cpp
  LIBS pbd::runtime
  LABELS security
  PROPERTIES TIMEOUT 60)
