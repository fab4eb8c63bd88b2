# capture stage: sources added by its owner
