"""The robot-PC line protocol, its emulator and its client (InMoov, NAO); docs/robots.md."""
