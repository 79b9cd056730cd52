// Constants and helpers shared by every stage. Include-only: the expander includes a file
// once per stage, so no include guard is needed.

const float PI = 3.14159265358979323846;

// The normalised value that an 8-bit unorm target stores as exactly the byte b (0..255).
float unorm8(float b) { return b / 255.0; }
