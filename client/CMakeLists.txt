# The client library and tools (client issue).
