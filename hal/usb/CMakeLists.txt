# Portable USB device stack; controller ports link against it.
add_library(qtrack_usb STATIC usbd.c)
target_include_directories(qtrack_usb PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(qtrack_usb PUBLIC qtrack_core)
