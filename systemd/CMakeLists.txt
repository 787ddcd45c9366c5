# The system integration facemorphd is installed with (issue 18): the units, the udev rules,
# sysusers.d and tmpfiles.d snippets and the default configuration (a Debian conffile).
# With the prefix /usr (the Debian packages) they go where Debian 12 keeps them: the units in
# systemd.pc's systemdsystemunitdir (/lib/systemd/system), the udev rules in /lib/udev/rules.d,
# the snippets in /usr/lib/{sysusers,tmpfiles}.d, the configuration in /etc/facemorph. Under
# any other prefix, below it (so an install by hand never writes outside its prefix). The
# units name /usr/sbin/facemorphd: they are for the /usr install.
include(GNUInstallDirs)
if(CMAKE_INSTALL_PREFIX STREQUAL "/usr")
  find_package(PkgConfig QUIET)
  if(PKG_CONFIG_FOUND)
    pkg_get_variable(FM_SYSTEMD_PC_UNITDIR systemd systemdsystemunitdir)
  endif()
  if(NOT FM_SYSTEMD_PC_UNITDIR)
    set(FM_SYSTEMD_PC_UNITDIR /lib/systemd/system)
  endif()
  set(fm_unit_dir ${FM_SYSTEMD_PC_UNITDIR})
  set(fm_udev_dir /lib/udev/rules.d)
  set(fm_lib_dir /usr/lib)
else()
  set(fm_unit_dir ${CMAKE_INSTALL_LIBDIR}/systemd/system)
  set(fm_udev_dir ${CMAKE_INSTALL_LIBDIR}/udev/rules.d)
  set(fm_lib_dir ${CMAKE_INSTALL_LIBDIR})
endif()
set(FM_SYSTEMD_UNIT_DIR ${fm_unit_dir} CACHE STRING "Where the systemd units are installed")
set(FM_UDEV_RULES_DIR ${fm_udev_dir} CACHE STRING "Where the udev rules are installed")
set(FM_SYSUSERS_DIR ${fm_lib_dir}/sysusers.d CACHE STRING "Where the sysusers.d snippet is installed")
set(FM_TMPFILES_DIR ${fm_lib_dir}/tmpfiles.d CACHE STRING "Where the tmpfiles.d snippet is installed")

install(FILES facemorphd.service facemorphd.socket DESTINATION ${FM_SYSTEMD_UNIT_DIR})
install(FILES 60-facemorph.rules DESTINATION ${FM_UDEV_RULES_DIR})
install(FILES sysusers.d/facemorph.conf DESTINATION ${FM_SYSUSERS_DIR})
install(FILES tmpfiles.d/facemorph.conf DESTINATION ${FM_TMPFILES_DIR})
install(FILES facemorphd.conf DESTINATION ${CMAKE_INSTALL_FULL_SYSCONFDIR}/facemorph)
