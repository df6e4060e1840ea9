/* Small WebGL2 helpers: programs with cached uniform locations, float render targets. */
"use strict";
const SWGL = (() => {
  function compile(gl, type, src, name) {
    const s = gl.createShader(type);
    gl.shaderSource(s, src);
    gl.compileShader(s);
    if (!gl.getShaderParameter(s, gl.COMPILE_STATUS)) {
      const log = gl.getShaderInfoLog(s);
      throw new Error(`shader ${name}: ${log}`);
    }
    return s;
  }
  function program(gl, name, defines = {}, vertexName = null) {
    const p = gl.createProgram();
    const vs = vertexName ? SW_GLSL.source(vertexName, defines) : SW_GLSL.fullscreenVS;
    gl.attachShader(p, compile(gl, gl.VERTEX_SHADER, vs, (vertexName || name) + " (vertex)"));
    gl.attachShader(p, compile(gl, gl.FRAGMENT_SHADER, SW_GLSL.source(name, defines), name));
    gl.linkProgram(p);
    if (!gl.getProgramParameter(p, gl.LINK_STATUS)) throw new Error(`program ${name}: ${gl.getProgramInfoLog(p)}`);
    const loc = {}, sizes = {};  // sizes: each active uniform's array length (1 for a non-array)
    const n = gl.getProgramParameter(p, gl.ACTIVE_UNIFORMS);
    for (let i = 0; i < n; i++) {
      const info = gl.getActiveUniform(p, i);
      const base = info.name.replace(/\[0\]$/, "");
      loc[base] = gl.getUniformLocation(p, info.name);
      sizes[base] = info.size;
    }
    return { p, loc, sizes, name, units: {} };
  }
  function texture(gl, w, h, internal, format, type, data, opts = {}) {
    const t = gl.createTexture();
    gl.bindTexture(gl.TEXTURE_2D, t);
    const levels = opts.levels || 1;
    gl.texStorage2D(gl.TEXTURE_2D, levels, internal, w, h);
    if (data) gl.texSubImage2D(gl.TEXTURE_2D, 0, 0, 0, w, h, format, type, data);
    const filt = opts.filter || gl.NEAREST;
    gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MIN_FILTER, opts.minFilter || filt);
    gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MAG_FILTER, filt);
    const wrap = opts.wrap || gl.CLAMP_TO_EDGE;
    gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_WRAP_S, wrap);
    gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_WRAP_T, wrap);
    return t;
  }
  function framebuffer(gl, textures, level = 0) {
    const fb = gl.createFramebuffer();
    gl.bindFramebuffer(gl.FRAMEBUFFER, fb);
    textures.forEach((t, i) => gl.framebufferTexture2D(gl.FRAMEBUFFER, gl.COLOR_ATTACHMENT0 + i, gl.TEXTURE_2D, t, level));
    gl.drawBuffers(textures.map((_, i) => gl.COLOR_ATTACHMENT0 + i));
    const st = gl.checkFramebufferStatus(gl.FRAMEBUFFER);
    if (st !== gl.FRAMEBUFFER_COMPLETE) throw new Error(`framebuffer incomplete (0x${st.toString(16)})`);
    gl.bindFramebuffer(gl.FRAMEBUFFER, null);
    return fb;
  }
  // bind textures to units in order and set the sampler uniforms
  function bindTextures(gl, prog, named) {
    let unit = 0;
    for (const [name, tex] of Object.entries(named)) {
      if (prog.loc[name] === undefined || prog.loc[name] === null) continue;
      gl.activeTexture(gl.TEXTURE0 + unit);
      gl.bindTexture(gl.TEXTURE_2D, tex);
      gl.uniform1i(prog.loc[name], unit);
      unit++;
    }
  }
  function b64bytes(s) {
    const bin = atob(s);
    const out = new Uint8Array(bin.length);
    for (let i = 0; i < bin.length; i++) out[i] = bin.charCodeAt(i);
    return out;
  }
  return { program, texture, framebuffer, bindTextures, b64bytes };
})();
