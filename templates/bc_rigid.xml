		<bc name="$name" node_set="$node_set" type="rigid">
			<rb>$rb</rb>
		</bc>
