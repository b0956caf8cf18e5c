# openapi-python-client configuration of tests/api/test_clients.py
post_hooks: []
package_name_override: foilpath_openapi_client
project_name_override: foilpath-openapi-client
