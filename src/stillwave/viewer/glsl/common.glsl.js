/* The GLSL chunk registry (STYLE.md: one chunk per *.glsl.js module, assembled with includes).
 * Each module adds SW_GLSL.<chunk>; a chunk names what it needs with `#include <chunk>` lines,
 * resolved depth-first, each chunk once per program. The offline kernel's constants are generated
 * by build.py from stillwave.render (one definition, in Python) and emitted as the first part of
 * the <constants> chunk. */
"use strict";
var SW_GLSL = {};
SW_GLSL.header = /* glsl */ `#version 300 es
precision highp float;
precision highp int;
precision highp sampler2D;
`;
SW_GLSL.kernelConstants = "";
SW_GLSL.defineConstants = function (consts, ints) {
  const lit = (v) => (Number.isInteger(v) ? v.toFixed(1) : String(v));
  SW_GLSL.kernelConstants = Object.entries(consts).map(([k, v]) =>
    ints.includes(k) ? `const int ${k} = ${v};` : `const float ${k} = ${lit(v)};`).join("\n") + "\n";
};
// the full source of the program whose main chunk is `entry`, with compile-time #defines
SW_GLSL.source = function (entry, defines = {}) {
  const seen = new Set();
  const expand = (key) => {
    if (seen.has(key)) return "";
    seen.add(key);
    if (typeof SW_GLSL[key] !== "string") throw new Error(`GLSL chunk <${key}> is not defined`);
    const text = key === "constants" ? SW_GLSL.kernelConstants + SW_GLSL.constants : SW_GLSL[key];
    return text.replace(/^#include <(\w+)>[ \t]*$/gm, (_, k) => expand(k));
  };
  const defs = Object.entries(defines).map(([k, v]) => `#define ${k} ${v}\n`).join("");
  return SW_GLSL.header + defs + expand(entry);
};
