# tests of pipeline/capture
