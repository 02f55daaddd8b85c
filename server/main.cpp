#include <cstdio>
int main() { std::puts("agv-station: under construction"); return 0; }
