# openapi-python-client configuration of tests/api/test_clients.py
post_hooks: []
package_name_override: foilpath_openapi_client
project_name_override: foilpath-openapi-client
# the generator knows JSON, text and octet-stream bodies only; the service's binary files
# keep their true media types in the schema and are read as bytes
content_type_overrides:
  image/png: application/octet-stream
  model/gltf-binary: application/octet-stream
  # the export's first media type: every format of the file download comes back as bytes
  application/vnd.google-earth.kml+xml: application/octet-stream
