# libmap: one target per module; data flows one way:
# core -> io -> store -> ops (and later geometry, features, sim, mapping, ...).

# vmap_add_module(NAME SOURCES... HEADERS... PUBLIC_LIBS... PRIVATE_LIBS...)
function(vmap_add_module name)
  cmake_parse_arguments(M "" "" "SOURCES;HEADERS;PUBLIC_LIBS;PRIVATE_LIBS" ${ARGN})
  add_library(vmap_${name} ${M_SOURCES})
  add_library(vmap::${name} ALIAS vmap_${name})
  target_include_directories(vmap_${name} PUBLIC
    $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>
    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  target_link_libraries(vmap_${name} PUBLIC ${M_PUBLIC_LIBS} PRIVATE ${M_PRIVATE_LIBS} vmap_warnings)
  set_target_properties(vmap_${name} PROPERTIES EXPORT_NAME ${name} POSITION_INDEPENDENT_CODE ON)
  install(TARGETS vmap_${name} EXPORT vmapTargets
          ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
  foreach(h IN LISTS M_HEADERS)
    get_filename_component(dir ${h} DIRECTORY)
    file(RELATIVE_PATH rel ${PROJECT_SOURCE_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/${dir})
    install(FILES ${h} DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/${rel})
  endforeach()
endfunction()

# Modules in dependency order. A module folder defines the target vmap_<folder>; later issues add
# folders (geometry, features, similarity, matching, sim, mapping, ...) to this list.
set(VMAP_MODULES core io store robot camera ops geometry features similarity matching mapping graph navigation sim navsim daemon)
set(VMAP_SKIP_MODULES "" CACHE STRING "Modules not to build (for working on a subset; e.g. sim;features)")
set(VMAP_PRESENT_MODULES "")
foreach(m IN LISTS VMAP_MODULES)
  if(NOT m IN_LIST VMAP_SKIP_MODULES AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${m}/CMakeLists.txt)
    add_subdirectory(${m})
    list(APPEND VMAP_PRESENT_MODULES vmap_${m})
  endif()
endforeach()

# vmap::map: the whole library.
add_library(vmap_map INTERFACE)
add_library(vmap::map ALIAS vmap_map)
target_link_libraries(vmap_map INTERFACE ${VMAP_PRESENT_MODULES})
set_target_properties(vmap_map PROPERTIES EXPORT_NAME map)
install(TARGETS vmap_map EXPORT vmapTargets)
