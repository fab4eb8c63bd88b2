# tests of pipeline/detection
