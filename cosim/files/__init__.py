"""Files the master opens and makes safely: archives and XML (special files refused) and its
temporaries. docs/architecture.md lists the modules.
"""
