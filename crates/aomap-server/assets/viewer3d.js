// 3D preview: a sphere or a plane shaded with the normal map and the AO under a sky/ground
// hemisphere light and a movable directional light. WebGL2 only; without it the viewer says so.
"use strict";

(function () {
  const VERTEX = `#version 300 es
in vec3 aPos;
in vec3 aNormal;
in vec3 aTangent;
in vec3 aBitangent;
in vec2 aUv;
uniform mat4 uProj;
uniform mat4 uView;
uniform mat4 uModel;
uniform vec2 uUvScale;
out vec3 vNormal;
out vec3 vTangent;
out vec3 vBitangent;
out vec3 vViewPos;
out vec2 vUv;
void main() {
  mat3 m = mat3(uView * uModel);
  vNormal = m * aNormal;
  vTangent = m * aTangent;
  vBitangent = m * aBitangent;
  vec4 viewPos = uView * uModel * vec4(aPos, 1.0);
  vViewPos = viewPos.xyz;
  vUv = aUv * uUvScale;
  gl_Position = uProj * viewPos;
}`;

  const FRAGMENT = `#version 300 es
precision highp float;
in vec3 vNormal;
in vec3 vTangent;
in vec3 vBitangent;
in vec3 vViewPos;
in vec2 vUv;
uniform sampler2D uNormalMap;
uniform sampler2D uAoMap;
uniform float uUseAo;
uniform float uDirectX;
uniform float uAmbient;
uniform vec3 uLightDir;
uniform vec3 uSkyUp;
out vec4 outColor;
void main() {
  vec3 t = texture(uNormalMap, vUv).rgb * 2.0 - 1.0;
  if (uDirectX > 0.5) t.y = -t.y;
  vec3 N = normalize(vNormal);
  vec3 T = normalize(vTangent);
  vec3 B = normalize(vBitangent);
  vec3 n = normalize(T * t.x + B * t.y + N * max(t.z, 0.0));
  float ao = mix(1.0, texture(uAoMap, vUv).r, uUseAo);
  vec3 albedo = vec3(0.72);
  float up = dot(n, uSkyUp) * 0.5 + 0.5;
  vec3 hemi = mix(vec3(0.16, 0.14, 0.13), vec3(0.62, 0.70, 0.82), up);
  vec3 L = normalize(uLightDir);
  float diffuse = max(dot(n, L), 0.0);
  vec3 V = normalize(-vViewPos);
  vec3 H = normalize(L + V);
  float spec = pow(max(dot(n, H), 0.0), 48.0) * 0.25 * step(0.0, diffuse);
  vec3 direct = vec3(1.0, 0.96, 0.88) * (albedo * diffuse + spec) * (1.0 - uAmbient * 0.6);
  vec3 ambient = albedo * hemi * uAmbient * 1.6 * ao;
  vec3 color = direct * mix(1.0, ao, 0.35 * uUseAo) + ambient;
  outColor = vec4(pow(color, vec3(1.0 / 2.2)), 1.0);
}`;

  function perspective(fovY, aspect, near, far) {
    const f = 1 / Math.tan(fovY / 2);
    const nf = 1 / (near - far);
    return new Float32Array([
      f / aspect, 0, 0, 0,
      0, f, 0, 0,
      0, 0, (far + near) * nf, -1,
      0, 0, 2 * far * near * nf, 0,
    ]);
  }

  function multiply(a, b) {
    const out = new Float32Array(16);
    for (let c = 0; c < 4; c++) {
      for (let r = 0; r < 4; r++) {
        let s = 0;
        for (let k = 0; k < 4; k++) s += a[k * 4 + r] * b[c * 4 + k];
        out[c * 4 + r] = s;
      }
    }
    return out;
  }

  function rotationX(a) {
    const c = Math.cos(a), s = Math.sin(a);
    return new Float32Array([1, 0, 0, 0, 0, c, s, 0, 0, -s, c, 0, 0, 0, 0, 1]);
  }

  function rotationY(a) {
    const c = Math.cos(a), s = Math.sin(a);
    return new Float32Array([c, 0, -s, 0, 0, 1, 0, 0, s, 0, c, 0, 0, 0, 0, 1]);
  }

  function translation(x, y, z) {
    return new Float32Array([1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, x, y, z, 1]);
  }

  // Interleaved vertices: position, normal, tangent (image right), bitangent (image up), uv.
  // Image row 0 is the top of the picture, so v grows downwards and "up" is −dv.
  function sphere(rings, segments) {
    const data = [];
    const index = [];
    for (let i = 0; i <= rings; i++) {
      const v = i / rings;
      const theta = v * Math.PI;
      const st = Math.sin(theta), ct = Math.cos(theta);
      for (let j = 0; j <= segments; j++) {
        const u = j / segments;
        const phi = u * 2 * Math.PI;
        const sp = Math.sin(phi), cp = Math.cos(phi);
        const p = [st * sp, ct, st * cp];
        data.push(...p, ...p, cp, 0, -sp, -ct * sp, st, -ct * cp, u, v);
      }
    }
    const row = segments + 1;
    for (let i = 0; i < rings; i++) {
      for (let j = 0; j < segments; j++) {
        const a = i * row + j, b = a + row;
        index.push(a, b, a + 1, a + 1, b, b + 1);
      }
    }
    return { data: new Float32Array(data), index: new Uint16Array(index), uvScale: [2, 1] };
  }

  function plane() {
    const data = [];
    const corners = [[-1, 1, 0, 0], [-1, -1, 0, 1], [1, 1, 1, 0], [1, -1, 1, 1]];
    for (const [x, y, u, v] of corners) {
      data.push(x, y, 0, 0, 0, 1, 1, 0, 0, 0, 1, 0, u, v);
    }
    return { data: new Float32Array(data), index: new Uint16Array([0, 1, 2, 2, 1, 3]), uvScale: [1, 1] };
  }

  class Viewer3D {
    constructor(canvas, message) {
      this.canvas = canvas;
      this.message = message;
      this.options = { shape: "sphere", ao: true, azimuth: -40, elevation: 35, ambient: 0.6, directx: false };
      this.yaw = 0.5;
      this.pitch = 0.35;
      this.distance = 3.4;
      this.pending = false;
      let gl = null;
      try {
        gl = canvas.getContext("webgl2", { antialias: true, preserveDrawingBuffer: true });
      } catch (e) {
        gl = null;
      }
      this.gl = gl;
      if (!gl) {
        this.fail("The 3D preview needs WebGL2, which this browser does not provide; the 2D views still work.");
        return;
      }
      try {
        this.setup();
      } catch (e) {
        this.gl = null;
        this.fail("The 3D preview could not start (" + e.message + "); the 2D views still work.");
        return;
      }
      canvas.addEventListener("webglcontextlost", (e) => {
        e.preventDefault();
        this.fail("The 3D preview lost its graphics context; reload the page to restore it.");
      });
      this.bindPointer();
    }

    get available() {
      return this.gl !== null;
    }

    fail(text) {
      this.message.textContent = text;
      this.message.hidden = false;
      this.canvas.hidden = true;
    }

    setup() {
      const gl = this.gl;
      const compile = (type, src) => {
        const s = gl.createShader(type);
        gl.shaderSource(s, src);
        gl.compileShader(s);
        if (!gl.getShaderParameter(s, gl.COMPILE_STATUS)) throw new Error(gl.getShaderInfoLog(s));
        return s;
      };
      const prog = gl.createProgram();
      gl.attachShader(prog, compile(gl.VERTEX_SHADER, VERTEX));
      gl.attachShader(prog, compile(gl.FRAGMENT_SHADER, FRAGMENT));
      gl.linkProgram(prog);
      if (!gl.getProgramParameter(prog, gl.LINK_STATUS)) throw new Error(gl.getProgramInfoLog(prog));
      this.prog = prog;
      this.loc = {};
      for (const name of ["uProj", "uView", "uModel", "uUvScale", "uNormalMap", "uAoMap", "uUseAo",
        "uDirectX", "uAmbient", "uLightDir", "uSkyUp"]) {
        this.loc[name] = gl.getUniformLocation(prog, name);
      }
      this.meshes = { sphere: this.upload(sphere(64, 128)), plane: this.upload(plane()) };
      this.normalTex = this.texture([128, 128, 255, 255]);
      this.aoTex = this.texture([255, 255, 255, 255]);
      this.maxSize = gl.getParameter(gl.MAX_TEXTURE_SIZE);
    }

    upload(mesh) {
      const gl = this.gl;
      const vao = gl.createVertexArray();
      gl.bindVertexArray(vao);
      const vbo = gl.createBuffer();
      gl.bindBuffer(gl.ARRAY_BUFFER, vbo);
      gl.bufferData(gl.ARRAY_BUFFER, mesh.data, gl.STATIC_DRAW);
      const stride = 14 * 4;
      const attrs = [["aPos", 3, 0], ["aNormal", 3, 3], ["aTangent", 3, 6], ["aBitangent", 3, 9], ["aUv", 2, 12]];
      for (const [name, size, offset] of attrs) {
        const l = gl.getAttribLocation(this.prog, name);
        if (l < 0) continue;
        gl.enableVertexAttribArray(l);
        gl.vertexAttribPointer(l, size, gl.FLOAT, false, stride, offset * 4);
      }
      const ibo = gl.createBuffer();
      gl.bindBuffer(gl.ELEMENT_ARRAY_BUFFER, ibo);
      gl.bufferData(gl.ELEMENT_ARRAY_BUFFER, mesh.index, gl.STATIC_DRAW);
      gl.bindVertexArray(null);
      return { vao, count: mesh.index.length, uvScale: mesh.uvScale };
    }

    texture(rgba) {
      const gl = this.gl;
      const tex = gl.createTexture();
      gl.bindTexture(gl.TEXTURE_2D, tex);
      gl.texImage2D(gl.TEXTURE_2D, 0, gl.RGBA, 1, 1, 0, gl.RGBA, gl.UNSIGNED_BYTE, new Uint8Array(rgba));
      gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_WRAP_S, gl.REPEAT);
      gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_WRAP_T, gl.REPEAT);
      return tex;
    }

    // Uploads an <img> (downscaled through a canvas when larger than the GPU allows).
    setImage(tex, img) {
      if (!this.gl || !img || !img.naturalWidth) return;
      const gl = this.gl;
      let source = img;
      const longest = Math.max(img.naturalWidth, img.naturalHeight);
      if (longest > this.maxSize) {
        const k = this.maxSize / longest;
        const c = document.createElement("canvas");
        c.width = Math.max(1, Math.floor(img.naturalWidth * k));
        c.height = Math.max(1, Math.floor(img.naturalHeight * k));
        c.getContext("2d").drawImage(img, 0, 0, c.width, c.height);
        source = c;
      }
      gl.bindTexture(gl.TEXTURE_2D, tex);
      gl.pixelStorei(gl.UNPACK_COLORSPACE_CONVERSION_WEBGL, gl.NONE);
      gl.pixelStorei(gl.UNPACK_PREMULTIPLY_ALPHA_WEBGL, false);
      gl.texImage2D(gl.TEXTURE_2D, 0, gl.RGBA, gl.RGBA, gl.UNSIGNED_BYTE, source);
      gl.generateMipmap(gl.TEXTURE_2D);
      gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MIN_FILTER, gl.LINEAR_MIPMAP_LINEAR);
      gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MAG_FILTER, gl.LINEAR);
      this.requestRender();
    }

    setNormalMap(img) { this.setImage(this.normalTex, img); }
    setAoMap(img) { this.setImage(this.aoTex, img); }

    setOptions(options) {
      Object.assign(this.options, options);
      this.requestRender();
    }

    bindPointer() {
      let last = null;
      this.canvas.addEventListener("pointerdown", (e) => {
        last = [e.clientX, e.clientY];
        this.canvas.setPointerCapture(e.pointerId);
      });
      this.canvas.addEventListener("pointermove", (e) => {
        if (!last) return;
        this.yaw += (e.clientX - last[0]) * 0.01;
        this.pitch = Math.max(-1.5, Math.min(1.5, this.pitch + (e.clientY - last[1]) * 0.01));
        last = [e.clientX, e.clientY];
        this.requestRender();
      });
      const end = () => { last = null; };
      this.canvas.addEventListener("pointerup", end);
      this.canvas.addEventListener("pointercancel", end);
      this.canvas.addEventListener("wheel", (e) => {
        e.preventDefault();
        this.distance = Math.max(1.8, Math.min(8, this.distance * Math.exp(e.deltaY * 0.001)));
        this.requestRender();
      }, { passive: false });
    }

    requestRender() {
      if (!this.gl || this.pending) return;
      this.pending = true;
      requestAnimationFrame(() => {
        this.pending = false;
        this.render();
      });
    }

    render() {
      const gl = this.gl;
      if (!gl || this.canvas.hidden) return;
      const dpr = Math.min(window.devicePixelRatio || 1, 2);
      const w = Math.max(1, Math.round(this.canvas.clientWidth * dpr));
      const h = Math.max(1, Math.round(this.canvas.clientHeight * dpr));
      if (this.canvas.width !== w || this.canvas.height !== h) {
        this.canvas.width = w;
        this.canvas.height = h;
      }
      gl.viewport(0, 0, w, h);
      gl.clearColor(0.075, 0.08, 0.09, 1);
      gl.clear(gl.COLOR_BUFFER_BIT | gl.DEPTH_BUFFER_BIT);
      gl.enable(gl.DEPTH_TEST);
      gl.enable(gl.CULL_FACE);
      const mesh = this.meshes[this.options.shape] || this.meshes.sphere;
      const o = this.options;
      gl.useProgram(this.prog);
      const view = translation(0, 0, -this.distance);
      const model = o.shape === "plane"
        ? multiply(rotationX(this.pitch * 0.6), rotationY(this.yaw * 0.6 - 0.3))
        : multiply(rotationX(this.pitch), rotationY(this.yaw));
      gl.uniformMatrix4fv(this.loc.uProj, false, perspective(0.62, w / h, 0.1, 50));
      gl.uniformMatrix4fv(this.loc.uView, false, view);
      gl.uniformMatrix4fv(this.loc.uModel, false, model);
      gl.uniform2fv(this.loc.uUvScale, mesh.uvScale);
      const az = o.azimuth * Math.PI / 180, el = o.elevation * Math.PI / 180;
      gl.uniform3f(this.loc.uLightDir, Math.sin(az) * Math.cos(el), Math.sin(el) * 0.6 + 0.25, Math.cos(az) * Math.cos(el) + Math.sin(el) * 0.5);
      // The sky is up in the world: the view matrix has no rotation.
      gl.uniform3f(this.loc.uSkyUp, 0, 1, 0);
      gl.uniform1f(this.loc.uUseAo, o.ao ? 1 : 0);
      gl.uniform1f(this.loc.uDirectX, o.directx ? 1 : 0);
      gl.uniform1f(this.loc.uAmbient, o.ambient);
      gl.activeTexture(gl.TEXTURE0);
      gl.bindTexture(gl.TEXTURE_2D, this.normalTex);
      gl.uniform1i(this.loc.uNormalMap, 0);
      gl.activeTexture(gl.TEXTURE1);
      gl.bindTexture(gl.TEXTURE_2D, this.aoTex);
      gl.uniform1i(this.loc.uAoMap, 1);
      gl.bindVertexArray(mesh.vao);
      gl.drawElements(gl.TRIANGLES, mesh.count, gl.UNSIGNED_SHORT, 0);
      gl.bindVertexArray(null);
      this.frames = (this.frames || 0) + 1;
      this.canvas.dataset.frames = String(this.frames);
    }
  }

  window.AoViewer3D = Viewer3D;
})();
