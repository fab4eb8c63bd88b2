# docs/ and the README as reference: links resolve, no issue numbers / dates / load averages, key tables only
# in docs/config.md; no issue numbers in code either; the README's layout map matches the tree, and tests
# mirror sources file for file (tests/docs/docs_test.py). Under a second, no data.
add_test(NAME docs.reference COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/docs_test.py)
set_tests_properties(docs.reference PROPERTIES TIMEOUT 60 LABELS not_cxx)
