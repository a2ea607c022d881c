		<bc name="$name" node_set="$node_set" type="prescribed displacement">
			<dof>$dof</dof>
			<value lc="$lc">$value</value>
			<relative>0</relative>
		</bc>
