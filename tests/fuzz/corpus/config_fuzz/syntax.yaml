tracker: [1, 2
