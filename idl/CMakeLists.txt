# The DDS data types, compiled by Cyclone's idlc at build time. Only sim/'s bridge links this.
idlc_generate(TARGET skylane_idl_gen FILES ${CMAKE_CURRENT_SOURCE_DIR}/skylane.idl WARNINGS no-implicit-extensibility)
add_library(skylane_idl INTERFACE)
target_link_libraries(skylane_idl INTERFACE skylane_idl_gen)
add_library(skylane::idl ALIAS skylane_idl)
