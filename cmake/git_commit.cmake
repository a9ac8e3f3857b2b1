# cmake -DSOURCE_DIR=... -DOUT=... -P git_commit.cmake: writes OUT, a header defining
# RTBENCH_GIT_COMMIT as the commit of SOURCE_DIR ("-dirty" when tracked files outside results/
# differ from it, "unknown" outside git). OUT is left untouched when unchanged, so nothing rebuilds.
execute_process(COMMAND git -C ${SOURCE_DIR} rev-parse HEAD
                OUTPUT_VARIABLE commit OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET RESULT_VARIABLE rc)
if(NOT rc EQUAL 0 OR NOT commit)
  set(commit "unknown")
else()
  # results/ is what rtbench writes, not an input of the binary.
  execute_process(COMMAND git -C ${SOURCE_DIR} diff --quiet HEAD -- . ":(exclude)results"
                  RESULT_VARIABLE dirty ERROR_QUIET)
  if(NOT dirty EQUAL 0)
    string(APPEND commit "-dirty")
  endif()
endif()
set(text "#define RTBENCH_GIT_COMMIT \"${commit}\"\n")
set(old "")
if(EXISTS ${OUT})
  file(READ ${OUT} old)
endif()
if(NOT old STREQUAL text)
  file(WRITE ${OUT} "${text}")
endif()
