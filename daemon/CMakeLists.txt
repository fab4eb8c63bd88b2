# binaries
