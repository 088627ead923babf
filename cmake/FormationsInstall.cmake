# formations_strip_build_only_links(TARGET...): wraps every plain `formations_warnings` in the
# link interface of the given targets (those that exist) in $<BUILD_INTERFACE:...>, so that the
# exported package neither needs nor installs it. A static library's PRIVATE links land in its
# INTERFACE_LINK_LIBRARIES as $<LINK_ONLY:...>; that is the case this catches. Libraries that
# already link $<BUILD_INTERFACE:formations_warnings> are left as they are.
function(formations_strip_build_only_links)
  foreach(target IN LISTS ARGN)
    if(NOT TARGET ${target})
      continue()
    endif()
    get_target_property(libs ${target} INTERFACE_LINK_LIBRARIES)
    if(NOT libs)
      continue()
    endif()
    set(patched "")
    foreach(lib IN LISTS libs)
      if(lib STREQUAL "formations_warnings" OR lib STREQUAL "$<LINK_ONLY:formations_warnings>")
        set(lib "$<BUILD_INTERFACE:${lib}>")
      endif()
      list(APPEND patched "${lib}")
    endforeach()
    set_property(TARGET ${target} PROPERTY INTERFACE_LINK_LIBRARIES "${patched}")
  endforeach()
endfunction()
