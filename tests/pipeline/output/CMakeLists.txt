# tests of pipeline/output
