# vcanoid CLI (see tools/cli)
