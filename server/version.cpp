namespace agv { const char* version() { return AGV_VERSION; } }
