# Tests by folder, beside what they test: tests/<area>/CMakeLists.txt.
file(GLOB _pbd_test_dirs RELATIVE ${CMAKE_CURRENT_SOURCE_DIR} CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*/CMakeLists.txt)
list(SORT _pbd_test_dirs)
foreach(_f ${_pbd_test_dirs})
  get_filename_component(_d ${_f} DIRECTORY)
  add_subdirectory(${_d})
endforeach()
