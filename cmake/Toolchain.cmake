# Compiler launcher, warnings and sanitizers shared by every target.

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_C_COMPILER_LAUNCHER "${CCACHE_PROGRAM}")
  set(CMAKE_CXX_COMPILER_LAUNCHER "${CCACHE_PROGRAM}")
endif()

# No architecture flags (-march, AVX) anywhere: Debian's PCL and Eigen-using libraries are built for
# generic x86-64, and mixing AVX-compiled Eigen code with them corrupts memory
# ("double free or corruption" in FPFH). Embree dispatches its own ISA at run time.
add_compile_options(-Wall -Wextra -Wpedantic -Wno-unused-parameter)

set(_san "")
if(VANTAGE_ASAN)
  list(APPEND _san address)
endif()
if(VANTAGE_UBSAN)
  list(APPEND _san undefined)
endif()
if(VANTAGE_TSAN)
  if(VANTAGE_ASAN)
    message(FATAL_ERROR "VANTAGE_TSAN cannot be combined with VANTAGE_ASAN")
  endif()
  list(APPEND _san thread)
endif()
if(_san)
  list(JOIN _san "," _san_list)
  add_compile_options(-fsanitize=${_san_list} -fno-omit-frame-pointer)
  add_link_options(-fsanitize=${_san_list})
endif()

# Helper: vantage_test(NAME SOURCES... LIBS ...) adds a GoogleTest executable.
function(vantage_test name)
  cmake_parse_arguments(T "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE ${T_LIBS} GTest::gtest GTest::gtest_main)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300)
endfunction()
