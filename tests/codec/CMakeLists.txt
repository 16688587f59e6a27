# tests for codec: being written
