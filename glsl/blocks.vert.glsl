// The ray pass draws only the pixel blocks where the surface may be seen:
// two triangles per run of such blocks, their corners already in
// normalised device coordinates (live_blocks in src/renderer.c).
layout(location = 0) in vec2 corner;

void main()
{
    gl_Position = vec4(corner, 0.0, 1.0);
}
