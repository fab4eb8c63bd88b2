# output stage: sources added by its owner
