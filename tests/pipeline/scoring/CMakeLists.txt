# tests of pipeline/scoring
