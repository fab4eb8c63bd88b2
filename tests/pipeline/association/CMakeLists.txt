# tests of pipeline/association
