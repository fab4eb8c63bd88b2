# tests of pipeline/features
