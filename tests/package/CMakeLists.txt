# A program that uses the installed package, for the package tests (tests/package.cmake):
# the registry seen with nscd::core alone and with nscd::nlopt (registry.cpp).
#
#   cmake -S tests/package -B BUILD -DCMAKE_PREFIX_PATH=PREFIX [-DNSCD_TEST_NLOPT=OFF]
cmake_minimum_required(VERSION 3.25)
project(nscd_package_test LANGUAGES CXX)

option(NSCD_TEST_NLOPT "Require and test nscd::nlopt (nscd built with NSCD_WITH_NLOPT)" ON)
if(NSCD_TEST_NLOPT)
  find_package(nscd 0.1 CONFIG REQUIRED COMPONENTS core nlopt)
else()
  find_package(nscd 0.1 CONFIG REQUIRED COMPONENTS core)
endif()
enable_testing()

add_executable(registry_core registry.cpp)
target_link_libraries(registry_core PRIVATE nscd::core)
target_compile_definitions(registry_core PRIVATE NSCD_EXPECT_NLOPT=0)
add_test(NAME registry_core COMMAND registry_core)

if(NSCD_TEST_NLOPT)
  add_executable(registry_nlopt registry.cpp)
  target_link_libraries(registry_nlopt PRIVATE nscd::core nscd::nlopt)
  target_compile_definitions(registry_nlopt PRIVATE NSCD_EXPECT_NLOPT=1)
  add_test(NAME registry_nlopt COMMAND registry_nlopt)
endif()
