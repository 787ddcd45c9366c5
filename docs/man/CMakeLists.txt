# The man pages (issue 18): facemorphd(8), facemorphd.conf(5), facemorphctl(1), facemorph(1).
# Written in man(7) roff by hand; `man -l docs/man/man8/facemorphd.8` shows one from the tree.
include(GNUInstallDirs)
if(FM_BUILD_DAEMON)
  install(FILES man8/facemorphd.8 DESTINATION ${CMAKE_INSTALL_MANDIR}/man8)
  install(FILES man5/facemorphd.conf.5 DESTINATION ${CMAKE_INSTALL_MANDIR}/man5)
endif()
if(FM_BUILD_TOOLS)
  install(FILES man1/facemorph.1 DESTINATION ${CMAKE_INSTALL_MANDIR}/man1)
  if(FM_BUILD_DAEMON)
    install(FILES man1/facemorphctl.1 DESTINATION ${CMAKE_INSTALL_MANDIR}/man1)
  endif()
endif()
