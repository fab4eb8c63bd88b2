# detection stage: sources added by its owner
