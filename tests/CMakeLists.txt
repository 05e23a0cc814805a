# Tests by folder, beside what they test: tests/<area>/CMakeLists.txt.
# Without the framework (-DPBD_WITH_FRAMEWORK=OFF) only the suites of DDS-free libraries are built.
set(_pbd_learning_only_tests seds experiment cli ur10 recorder executor preprocessor trainer pipeline safety mcap vision)
file(GLOB _pbd_test_dirs RELATIVE ${CMAKE_CURRENT_SOURCE_DIR} CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*/CMakeLists.txt)
list(SORT _pbd_test_dirs)
foreach(_f ${_pbd_test_dirs})
  get_filename_component(_d ${_f} DIRECTORY)
  if(PBD_WITH_FRAMEWORK OR _d IN_LIST _pbd_learning_only_tests)
    add_subdirectory(${_d})
  endif()
endforeach()
