openapi: 3.0.3
info:
  title: lodglobe serve
  version: "1"
  description: >
    Multiresolution scalar meshes (.lod v1 files) over HTTP. The WebSocket stream at
    /api/v1/datasets/{id}/stream is described in server/README.md ("Streaming protocol").
    Every error body is an Error object.
paths:
  /api/v1/datasets:
    get:
      summary: The data sets being served
      responses:
        "200": {description: The list, content: {application/json: {schema: {$ref: "#/components/schemas/DatasetList"}}}}
        "503": {$ref: "#/components/responses/Error"}
  /api/v1/datasets/{id}:
    get:
      summary: One data set's metadata, error curve and chunk index
      parameters: [{$ref: "#/components/parameters/id"}]
      responses:
        "200": {description: Metadata, headers: {ETag: {schema: {type: string}}}, content: {application/json: {schema: {$ref: "#/components/schemas/DatasetDetail"}}}}
        "304": {description: Not modified (If-None-Match)}
        "404": {$ref: "#/components/responses/Error"}
  /api/v1/datasets/{id}/mesh:
    get:
      summary: The mesh at a chosen resolution (LodDataset::mesh_at), cached
      description: Give exactly one of vertices, error, fraction.
      parameters:
        - {$ref: "#/components/parameters/id"}
        - {name: vertices, in: query, schema: {type: integer}, description: "m (base) to n (full)"}
        - {name: error, in: query, schema: {type: number, minimum: 0}, description: "relative L2 error; the smallest count of the error curve meeting it"}
        - {name: fraction, in: query, schema: {type: number, minimum: 0, maximum: 1}, description: "of n, at least m"}
        - {name: format, in: query, schema: {type: string, enum: [glb, glb-raw, drc, ply, json, gltf, values], default: glb}, description: "glb: glTF binary with KHR_draco_mesh_compression; glb-raw (= gltf): uncompressed glTF binary; values: only the values, float64 little-endian in stream order. For a data set with a no-data mask (metadata.mask), every mesh format flags the vertices where the source had no data: json `no_data` (vertex list), ply uchar property `no_data`, glb/glb-raw attribute `_NO_DATA` (UNSIGNED_BYTE), drc a GENERIC UINT8 attribute named no_data"}
        - {name: If-None-Match, in: header, schema: {type: string}}
        - {name: Accept-Encoding, in: header, schema: {type: string}, description: "gzip is applied to ply and json"}
      responses:
        "200":
          description: The mesh
          headers:
            ETag: {schema: {type: string}}
            X-Lodglobe-Vertices: {schema: {type: integer}}
            Content-Encoding: {schema: {type: string, enum: [gzip]}}
            Vary: {schema: {type: string}}
          content:
            application/x-ply: {schema: {type: string, format: binary}}
            application/json: {schema: {type: object}}
            model/gltf-binary: {schema: {type: string, format: binary}}
            application/vnd.google.draco: {schema: {type: string, format: binary}}
        "304": {description: Not modified}
        "400": {$ref: "#/components/responses/Error"}
        "404": {$ref: "#/components/responses/Error"}
        "501": {$ref: "#/components/responses/Error"}
  /api/v1/datasets/{id}/base:
    get:
      summary: The base mesh (Draco bytes of the file), immutable
      parameters: [{$ref: "#/components/parameters/id"}, {$ref: "#/components/parameters/v"}, {$ref: "#/components/parameters/Range"}]
      responses:
        "200": {$ref: "#/components/responses/Piece"}
        "206": {$ref: "#/components/responses/Piece"}
        "304": {description: Not modified}
        "404": {$ref: "#/components/responses/Error"}
        "416": {$ref: "#/components/responses/Error"}
  /api/v1/datasets/{id}/chunks/{i}:
    get:
      summary: Chunk i of the record stream (the file's bytes), immutable
      parameters:
        - {$ref: "#/components/parameters/id"}
        - {name: i, in: path, required: true, schema: {type: integer, minimum: 0}}
        - {$ref: "#/components/parameters/v"}
        - {$ref: "#/components/parameters/Range"}
      responses:
        "200": {$ref: "#/components/responses/Piece"}
        "206": {$ref: "#/components/responses/Piece"}
        "304": {description: Not modified}
        "400": {$ref: "#/components/responses/Error"}
        "404": {$ref: "#/components/responses/Error"}
        "416": {$ref: "#/components/responses/Error"}
  /api/v1/datasets/{id}/stream:
    get:
      summary: WebSocket stream (see server/README.md)
      parameters:
        - {$ref: "#/components/parameters/id"}
        - {name: vertices, in: query, schema: {type: integer}}
        - {name: error, in: query, schema: {type: number}}
        - {name: fraction, in: query, schema: {type: number}}
        - {name: from, in: query, schema: {type: integer}, description: "resume from the chunk holding this record"}
        - {name: base, in: query, schema: {type: integer, enum: [0, 1]}}
      responses:
        "101": {description: Switching protocols}
        "400": {$ref: "#/components/responses/Error"}
        "404": {$ref: "#/components/responses/Error"}
        "426": {$ref: "#/components/responses/Error"}
  /healthz:
    get: {summary: Liveness, responses: {"200": {description: '{"status":"ok"}'}}}
  /readyz:
    get: {summary: Readiness (data loaded), responses: {"200": {description: Ready}, "503": {description: Loading or no data set}}}
  /metrics:
    get: {summary: Prometheus text format 0.0.4, responses: {"200": {description: Metrics, content: {text/plain: {schema: {type: string}}}}}}
components:
  parameters:
    id: {name: id, in: path, required: true, schema: {type: string}, description: "the .lod file's stem"}
    v: {name: v, in: query, schema: {type: string}, description: "the data set's fingerprint; another version answers 404"}
    Range: {name: Range, in: header, schema: {type: string, example: "bytes=0-1023"}, description: "one range; several are ignored (200)"}
  responses:
    Error:
      description: An error
      content: {application/json: {schema: {$ref: "#/components/schemas/Error"}}}
    Piece:
      description: Immutable bytes
      headers:
        ETag: {schema: {type: string}, description: strong}
        Cache-Control: {schema: {type: string, example: "public, max-age=31536000, immutable"}}
        Accept-Ranges: {schema: {type: string}}
        Content-Range: {schema: {type: string}}
      content: {application/octet-stream: {schema: {type: string, format: binary}}}
  schemas:
    Error:
      type: object
      required: [error, detail]
      properties: {error: {type: string}, detail: {type: string}}
    DatasetSummary:
      type: object
      properties:
        id: {type: string}
        name: {type: string}
        n: {type: integer}
        m: {type: integer}
        records: {type: integer}
        chunk_count: {type: integer}
        chunk_records: {type: integer}
        bytes: {type: integer}
        fingerprint: {type: string}
        links: {type: object, additionalProperties: {type: string}}
    DatasetList:
      type: object
      properties: {datasets: {type: array, items: {$ref: "#/components/schemas/DatasetSummary"}}}
    DatasetDetail:
      allOf:
        - {$ref: "#/components/schemas/DatasetSummary"}
        - type: object
          properties:
            base_bytes: {type: integer}
            error_curve: {type: array, items: {type: object, properties: {vertices: {type: integer}, relative_l2: {type: number}}}}
            metadata: {type: object}
            chunks: {type: array, items: {type: object, properties: {index: {type: integer}, first_record: {type: integer}, record_count: {type: integer}, bytes: {type: integer}}}}
