# features stage: sources added by its owner
