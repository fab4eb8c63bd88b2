# scoring stage: sources added by its owner
