"""The TSM as RDF under the TSM ontology (FORMATS.md 6, ``tsm.ttl``): terms, IRIs, emission, parsing, formats."""
