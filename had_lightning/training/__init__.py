"""Lightning around the plain networks: modules, the HAD validation callback, fit/test."""
