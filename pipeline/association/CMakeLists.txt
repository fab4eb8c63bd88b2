# association stage: sources added by its owner
