<?xml version="1.0" encoding="ISO-8859-1"?>
<!-- $comment -->
<febio_spec version="4.0">
	<Module type="solid">
		<units>mm-N-s</units>
	</Module>
$control	<Material>
$materials
	</Material>
$mesh
	<MeshDomains>
$domains
	</MeshDomains>
	<Boundary>
$boundary
	</Boundary>
$rigid	<Contact>
$contacts
	</Contact>
$steps	<LoadData>
$load_data
	</LoadData>
	<Output>
$output
	</Output>
</febio_spec>
